/**
 * What the browser benchmark scripts share (bench-lock-crowd.mjs, bench-lock-single.mjs, bench-steps.mjs): the
 * production build unless --no-build, the test server and headless Chromium, the load average,
 * medians.
 */
import { spawnSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import { loadavg } from 'node:os';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS_LIST, ROOT, serve } from '../tests/browser/server.mjs';

/** The 1 / 5 / 15-minute load averages, "a / b / c". */
export const load = () => loadavg().map((v) => v.toFixed(1)).join(' / ');

/** The median of the numbers a (the mean of the middle two for an even count). */
export const median = (a) => { const s = [...a].sort((x, y) => x - y), n = s.length; return n % 2 ? s[(n - 1) / 2] : (s[n / 2 - 1] + s[n / 2]) / 2; };

/** `npx vite build` unless args holds --no-build; Chromium installed when it is missing
 *  (scripts/ensure-chromium.sh); then the server of dist/ and Chromium, and the load average before the runs. */
export async function startBrowser(args) {
  if (!args.includes('--no-build')) {
    const r = spawnSync('npx', ['vite', 'build', '--logLevel', 'warn'], { cwd: ROOT, stdio: 'inherit' });
    if (r.status !== 0) throw new Error('vite build failed');
  }
  if (!existsSync('/usr/bin/chromium')) {
    const r = spawnSync('bash', ['scripts/ensure-chromium.sh'], { cwd: ROOT, stdio: 'inherit' });
    if (r.status !== 0) throw new Error('scripts/ensure-chromium.sh failed: Chromium is needed at /usr/bin/chromium');
  }
  const server = await serve();
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: CHROMIUM_ARGS_LIST });
  return { server, browser, loadBefore: load() };
}

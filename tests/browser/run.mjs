/**
 * Browser tests: the production build (dist/, built by `vite build`) served cross-origin
 * isolated by server.mjs, driven in headless Debian Chromium through playwright-core.
 *
 * usage: node tests/browser/run.mjs [name filter]
 * Every tests/browser/*.test.mjs exports `tests`: [{ name, run(ctx) }], run in file order, each
 * with its own page and a time limit. Prints one line per test and a closing
 * "N passed, M failed"; exits 1 when any test failed. HERD_MODELS=folder serves another models
 * folder (index.json + model folders) instead of the bundled one.
 */
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS_LIST, ROOT, serve } from './server.mjs';
const TEST_TIMEOUT_MS = 150_000;

function fail(msg) {
  console.error(`browser tests: ${msg}`);
  console.log('0 passed, 1 failed');
  process.exit(1);
}

if (!existsSync('/usr/bin/chromium')) fail('/usr/bin/chromium is missing: run bash scripts/ensure-chromium.sh');
if (!existsSync(join(ROOT, 'dist', 'index.html'))) fail('dist/index.html is missing: run npx vite build first');

const filter = process.argv[2] ?? '';
const files = readdirSync(join(ROOT, 'tests', 'browser')).filter((f) => f.endsWith('.test.mjs')).sort();
const tests = [];
for (const f of files) {
  const mod = await import(pathToFileURL(join(ROOT, 'tests', 'browser', f)).href);
  for (const t of mod.tests) if (`${f} ${t.name}`.includes(filter)) tests.push({ file: f, ...t });
}

const server = await serve();
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: CHROMIUM_ARGS_LIST });
const tmp = mkdtempSync(join(tmpdir(), 'herd-browser-'));

/** What every test gets. */
const ctx = {
  root: ROOT,
  url: server.url,
  tmp,
  browser,
  /** A fresh page with console errors and crashes collected in page.problems. */
  async newPage() {
    const context = await browser.newContext({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
    const page = await context.newPage();
    page.problems = [];
    page.on('pageerror', (e) => page.problems.push(`page error: ${e.message}`));
    page.on('crash', () => page.problems.push('the page crashed'));
    return page;
  },
  /** Open the app and wait until its default model is loaded (status 'ready'). The tests skip
   *  the load-time warm-up (?warmup_ms=0): it only saves time for a person's first generation. */
  async openApp(query = '?warmup_ms=0') {
    const page = await ctx.newPage();
    await page.goto(`${server.url}${query}`);
    await page.waitForFunction(() => ['ready', 'error'].includes(window.__herd?.status), null, { timeout: 60_000 });
    const status = await page.evaluate(() => window.__herd.status);
    if (status !== 'ready') throw new Error(`the app did not open its default model: ${await page.innerText('#errors')}`);
    return page;
  },
  /** Stop the calling test as skipped (for example: a corpus file beside the repository is absent). */
  skip(reason) {
    throw Object.assign(new Error(reason), { skipped: true });
  },
  /** Run .venv/bin/python with these arguments; returns stdout, throws with stderr on failure. */
  python(args) {
    const r = spawnSync(join(ROOT, '.venv', 'bin', 'python'), args, { cwd: ROOT, encoding: 'utf8', maxBuffer: 64 << 20 });
    if (r.status !== 0) throw new Error(`python ${args.join(' ')} failed (${r.status}): ${r.stderr}`);
    return r.stdout;
  },
};

let passed = 0, failed = 0, skipped = 0;
for (const t of tests) {
  const t0 = Date.now();
  let timer;
  try {
    await Promise.race([
      t.run(ctx),
      new Promise((_, reject) => { timer = setTimeout(() => reject(new Error(`timed out after ${TEST_TIMEOUT_MS / 1000} s`)), TEST_TIMEOUT_MS); }),
    ]);
    passed++;
    console.log(`ok    ${t.file} > ${t.name} (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
  } catch (e) {
    if (e?.skipped) {
      skipped++;
      console.log(`skip  ${t.file} > ${t.name}: ${e.message}`);
      continue;
    }
    failed++;
    console.log(`FAIL  ${t.file} > ${t.name} (${((Date.now() - t0) / 1000).toFixed(1)} s)\n      ${String(e?.stack ?? e).split('\n').join('\n      ')}`);
  } finally {
    clearTimeout(timer);
    for (const c of browser.contexts()) await c.close().catch(() => {});
  }
}
await browser.close();
await server.close();
rmSync(tmp, { recursive: true, force: true });
console.log(`${passed} passed, ${failed} failed${skipped ? `, ${skipped} skipped` : ''}`);
process.exit(failed ? 1 : 0);

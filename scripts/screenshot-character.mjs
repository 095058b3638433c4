/**
 * node scripts/screenshot-character.mjs: writes docs/character.png, the single view playing a
 * variation on the bundled spider's character (web/public/models/spider/character.glb) beside the
 * training clip, for the README's "Your own character".
 *
 * usage: node scripts/screenshot-character.mjs [--no-build] [--character FILE] [--out docs/character.png]
 * --character drops FILE (a .glb, .gltf or .fbx) on the page first, as a user would. The
 * production build in headless Debian Chromium (tests/browser/server.mjs), one variation of 6 s
 * at seed 3, paused 2.5 s in, every motion framed from the perspective preset.
 */
import { spawnSync } from 'node:child_process';
import { join, resolve } from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS_LIST, ROOT, serve } from '../tests/browser/server.mjs';

const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const out = resolve(opt('--out', join(ROOT, 'docs', 'character.png')));
const dropped = opt('--character', null);

if (!args.includes('--no-build')) {
  const r = spawnSync('npx', ['vite', 'build', '--logLevel', 'warn'], { cwd: ROOT, stdio: 'inherit' });
  if (r.status !== 0) throw new Error(`vite build exited ${r.status}`);
}
const server = await serve();
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: CHROMIUM_ARGS_LIST });
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  page.on('pageerror', (e) => process.stderr.write(`[page error] ${e.message}\n`));
  await page.goto(`${server.url}?warmup_ms=0`);
  await page.waitForFunction(() => ['ready', 'error'].includes(window.__herd?.status), null, { timeout: 120_000 });
  if (dropped) {
    await page.setInputFiles('#file-input', [resolve(dropped)]);
    await page.waitForFunction((n) => window.__herd.character()?.name === n || !document.getElementById('errors').hidden, dropped.split('/').pop());
  }
  if (!(await page.isHidden('#errors'))) throw new Error(`the page shows an error: ${await page.innerText('#errors')}`);
  if (!(await page.evaluate(() => window.__herd.character()))) throw new Error('no character is shown');
  await page.fill('#n-variations', '1');
  await page.fill('#length', '6');
  await page.fill('#seed', '3');
  await page.click('#generate');
  await page.waitForFunction(() => window.__herd.status === 'ready' && window.__herd.lastTimings, null, { timeout: 120_000 });
  await page.click('#play'); // pause
  await page.evaluate(() => {
    const s = document.getElementById('scrub');
    s.value = String(2.5 / Math.max(1e-9, window.__herd.playback().duration) * Number(s.max));
    s.dispatchEvent(new Event('input', { bubbles: true }));
  });
  await page.click('#frame-all');
  await page.evaluate(() => { document.getElementById('panel').scrollTop = 0; });
  await page.waitForTimeout(500);
  await page.screenshot({ path: out });
  process.stderr.write(`wrote ${out}: ${await page.innerText('#character-info')}\n`);
} finally {
  await browser.close();
  await server.close();
}

/**
 * node scripts/bench-crowd.mjs: how the crowd page (web/crowd.html) performs in headless
 * Chromium on the default model; writes the "## Crowd" section of docs/benchmarks.md.
 *
 * usage: node scripts/bench-crowd.mjs [--no-build] [--url URL] [--steps K] [--out docs/benchmarks.md] [--bodies]
 *   --url: benchmark an already running server of the production build instead of serving dist/.
 *   --bodies: only the crowd drawn as the model's character against sticks, written to the
 *   "## Crowd: bodies" section instead (scripts/bench-crowd-bodies.mjs).
 * Measured, through the page's own form and window.__crowd:
 * - generation: a crowd of 50 and of 200 agents, every agent 10 s long (seamless loops, pure
 *   noise start, K DDIM steps, the page's batching), click to last agent shown;
 * - frame time of the animated crowd (drawn as sticks) for 50, 200 and 500 agents: the mean interval between
 *   requestAnimationFrame callbacks over 4 s, and per frame the posing cost (FK of every agent,
 *   blending, bone matrices) and the renderer.render() call. 200 and 500 agents reuse the 50
 *   generated motions (window.__crowd.replicate), newly placed: drawing cost does not depend on
 *   which motion an agent plays.
 * The 2 CPU cores of this machine are shared with other work; the load average is reported.
 * HERD_MODELS=folder benchmarks another models folder (index.json + model folders).
 */
import { spawnSync } from 'node:child_process';
import { existsSync, readFileSync, renameSync, writeFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { cpus, loadavg } from 'node:os';
import { join, resolve } from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS_LIST, ROOT, serve } from '../tests/browser/server.mjs';
import { bodiesSection } from './bench-crowd-bodies.mjs';

const SECTION = '## Crowd';
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const out = resolve(opt('--out', join(ROOT, 'docs', 'benchmarks.md')));
const steps = Number(opt('--steps', '8'));
const SECONDS = 10;
const log = (s) => process.stderr.write(`${s}\n`);
const load = () => loadavg().map((v) => v.toFixed(1)).join(' / ');

if (!args.includes('--no-build') && !args.includes('--url')) {
  log('[bench-crowd] vite build');
  const r = spawnSync('npx', ['vite', 'build', '--logLevel', 'warn'], { cwd: ROOT, stdio: 'inherit' });
  if (r.status !== 0) throw new Error('vite build failed');
}
let server = null, base = opt('--url', null);
if (!base) {
  if (!existsSync(join(ROOT, 'dist', 'crowd.html'))) {
    throw new Error('dist/crowd.html is missing: vite.config.ts must list web/crowd.html in build.rollupOptions.input');
  }
  server = await serve();
  base = server.url;
}
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: CHROMIUM_ARGS_LIST });
const context = await browser.newContext({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
async function openPage(query = '') {
  const p = await context.newPage();
  p.on('pageerror', (e) => log(`[page error] ${e.message}`));
  await p.goto(`${base}crowd.html${query}`);
  await p.waitForFunction(() => ['ready', 'error'].includes(window.__crowd?.status), null, { timeout: 120_000 });
  if ((await p.evaluate(() => window.__crowd.status)) !== 'ready') throw new Error(`the crowd page did not open its model: ${await p.innerText('#errors')}`);
  return p;
}
const mainPage = await openPage(), page = mainPage;
const info = await page.evaluate(() => ({ ...window.__crowd.info, model: window.__crowd.model, ua: navigator.userAgent, cores: navigator.hardwareConcurrency }));
const renderer = await page.evaluate(() => {
  const gl = document.createElement('canvas').getContext('webgl2');
  const ext = gl?.getExtension('WEBGL_debug_renderer_info');
  return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl?.getParameter(gl.RENDERER) ?? 'unknown';
});
const loadBefore = load();

async function generate(count, min = SECONDS, max = SECONDS, page = mainPage) {
  await page.fill('#count', String(count));
  await page.fill('#min-length', String(min));
  await page.fill('#max-length', String(max));
  await page.fill('#steps', String(steps));
  await page.fill('#seed', '1');
  await page.setChecked('#loop', true);
  await page.fill('#closeness', '0');
  await page.evaluate(() => { window.__before = window.__crowd.lastRun; });
  const t0 = Date.now();
  await page.click('#generate');
  await page.waitForFunction(() => (window.__crowd.status === 'ready' && window.__crowd.lastRun !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 900_000, polling: 200 });
  const err = await page.evaluate(() => (document.getElementById('errors').hidden ? '' : document.getElementById('errors').innerText));
  if (err) throw new Error(`generation failed: ${err}`);
  const r = await page.evaluate(() => window.__crowd.lastRun);
  log(`[bench-crowd] ${count} agents x ${min}-${max} s, ${steps} steps, ${page === mainPage ? 'batches of up to 4' : 'batches of 1'}: ${(r.wallMs / 1000).toFixed(1)} s (${r.batches} batches; ${((Date.now() - t0) / 1000).toFixed(1)} s from the test's click)`);
  return r;
}

async function frames(count) {
  if (count !== (await page.evaluate(() => window.__crowd.count))) await page.evaluate((n) => window.__crowd.replicate(n), count);
  await page.waitForTimeout(1000);
  await page.evaluate(() => window.__crowd.resetTiming());
  await page.waitForTimeout(4000);
  const t = await page.evaluate(() => window.__crowd.timing());
  const style = await page.evaluate(() => (window.__crowd.bodiesShown() ? `${window.__crowd.bodiesShown()} bodies`
    : document.getElementById('solid-bones').checked ? 'solid bones' : 'line bones'));
  log(`[bench-crowd] ${count} agents, ${style}: ${t.frameMs.toFixed(1)} ms/frame over ${t.frames} frames, posing ${t.poseMs.toFixed(2)} ms, render call ${t.drawMs.toFixed(2)} ms`);
  return t;
}

/** Write `body` as the section `heading` of the benchmarks file (replacing it when there). */
function writeSection(heading, body) {
  const text = existsSync(out) ? readFileSync(out, 'utf8') : '# Benchmarks\n';
  const block = `${heading}\n\n${body.trim()}\n`;
  const re = new RegExp(`^${heading}\\n[\\s\\S]*?(?=^## |(?![\\s\\S]))`, 'm');
  const next = re.test(text) ? text.replace(re, `${block}\n`).trimEnd() + '\n' : `${text.trimEnd()}\n\n${block}`;
  writeFileSync(`${out}.tmp`, next);
  renameSync(`${out}.tmp`, out);
  log(`[bench-crowd] wrote ${heading} to ${out}`);
}
const manifestOf = (model) => JSON.parse(readFileSync(join(process.env.HERD_MODELS ? resolve(process.env.HERD_MODELS) : join(ROOT, 'dist', 'models'), model, 'manifest.json'), 'utf8'));

if (args.includes('--bodies')) {
  const body = await bodiesSection({ page, info, renderer, loadBefore, load, generate, frames, log, seconds: SECONDS, steps, manifest: manifestOf(info.model) });
  await browser.close();
  if (server) await server.close();
  console.log(body);
  writeSection('## Crowd: bodies', body);
  process.exit(0);
}

// The sticks: the "Bodies" box off (the page turns it on for a model with a character).
if (!(await page.isDisabled('#bodies'))) await page.setChecked('#bodies', false);
// Three runs of the headline case (the machine is shared: the spread shows how much that matters).
const gen50runs = [await generate(50), await generate(50), await generate(50)];
const gen50 = [...gen50runs].sort((a, b) => a.wallMs - b.wallMs)[1];
// Export: click to download of the zip (50 BVH files + placements.json), built on the main thread.
let t0 = Date.now();
const [zip] = await Promise.all([page.waitForEvent('download'), page.click('#download-zip')]);
const zipMs = Date.now() - t0;
const zipBytes = (await readFile(await zip.path())).length;
log(`[bench-crowd] crowd zip of 50 agents: ${(zipBytes / 1e6).toFixed(1)} MB in ${(zipMs / 1000).toFixed(1)} s`);
// The page's own choice first (lines on a software renderer), then solid instanced bones.
const auto = await page.evaluate(() => (document.getElementById('solid-bones').checked ? 'mesh' : 'lines'));
const f = { lines: {}, mesh: {} };
for (const n of [50, 200, 500]) {
  for (const style of [auto, auto === 'mesh' ? 'lines' : 'mesh']) {
    await page.setChecked('#solid-bones', style === 'mesh');
    f[style][n] = await frames(n);
  }
}
await page.setChecked('#solid-bones', true);
await page.setChecked('#shadows', true);
const shadow200 = await frames(200);
await page.setChecked('#shadows', false);
await page.setChecked('#solid-bones', auto === 'mesh');
const gen200 = await generate(200);
const genMixed = await generate(50, SECONDS - 2, SECONDS + 2);
await mainPage.close();
const genSingle = await generate(50, SECONDS, SECONDS, await openPage('?batch=1'));
const loadAfter = load();
await browser.close();
if (server) await server.close();

const m = manifestOf(info.model);
const fps = (t) => (1000 / t.frameMs).toFixed(1);
const pct = (t) => `${((100 * t.poseMs) / t.frameMs).toFixed(1)}%`;
const row = (n, bones, t) => `| ${n} | ${bones} | ${t.frameMs.toFixed(1)} | ${fps(t)} | ${t.poseMs.toFixed(2)} | ${pct(t)} | ${t.drawMs.toFixed(2)} |`;
const s = (ms) => `${(ms / 1000).toFixed(1)} s`;
const s2 = (ms) => `${(ms / 1000).toFixed(2)} s`;
const trained = m.training.steps ? `, trained ${m.training.steps} steps in ${((m.training.seconds ?? 0) / 60).toFixed(1)} min` : '';
const body = `
Measured by \`node scripts/bench-crowd.mjs\` on ${new Date().toISOString().slice(0, 10)}: the production build in headless
Debian Chromium (${info.ua.match(/Chrome\/[\d.]+/)?.[0] ?? 'Chromium'}, WebGL renderer "${renderer}", i.e. software rendering on the CPU),
${cpus().length} CPU cores (${cpus()[0]?.model.trim() ?? 'unknown'}), viewport 1280x720, model "${info.model}"
(${m.skeleton.names.length} joints + ${m.skeleton.end_sites.length} End Sites, ${m.model.parameters.toLocaleString('en')} parameters,
receptive field ${m.model.receptive_field} frames${trained}), ONNX Runtime Web WASM with ${info.threads} threads. The machine's load average
(1 / 5 / 15 min) was ${loadBefore} at the start and ${loadAfter} at the end: other jobs shared the 2 cores, so every
number here is pessimistic for this machine.

Generation (every agent ${SECONDS} s = ${Math.round(SECONDS / m.frame_time)} frames, seamless loops, ${steps} DDIM steps, batches of up to 4 agents
of equal length, one progress bar; agents appear as their batch finishes; the crowd is drawn at 2 fps meanwhile):

| crowd | click to last agent | batches | per agent |
|---|---|---|---|
| 50 x ${SECONDS} s (median of 3 runs: ${gen50runs.map((r) => s(r.wallMs)).join(', ')}) | ${s(gen50.wallMs)} | ${gen50.batches} | ${s2(gen50.wallMs / 50)} |
| 200 x ${SECONDS} s | ${s(gen200.wallMs)} | ${gen200.batches} | ${s2(gen200.wallMs / 200)} |
| 50 x ${SECONDS - 2} to ${SECONDS + 2} s, each its own length | ${s(genMixed.wallMs)} | ${genMixed.batches} | ${s2(genMixed.wallMs / 50)} |
| 50 x ${SECONDS} s, batches of 1 (crowd.html?batch=1) | ${s(genSingle.wallMs)} | ${genSingle.batches} | ${s2(genSingle.wallMs / 50)} |

Goal "50 distinct ${SECONDS}-second variations in at most 20 s here": ${gen50.wallMs <= 20000 ? 'met' : 'not met'} (median ${s(gen50.wallMs)}).
A seamless loop pads the network's input by ${Math.ceil(m.model.receptive_field / 2)} frames on each side (half the receptive field), so each
${Math.round(SECONDS / m.frame_time)}-frame agent costs ${Math.round(SECONDS / m.frame_time) + 2 * Math.ceil(m.model.receptive_field / 2)} frames per network call.
A batch holds agents of equal length only (a loop must be sampled at exactly its own length); agents draw their lengths
on a 0.5 s grid, handed out in sorted order, so a crowd of mixed lengths still runs in batches (third row). Steps:
${steps} DDIM steps, the crowd page's default (the single view defaults to 50).

Export: the zip of the 50-agent crowd (50 BVH files with the placements baked in, plus placements.json, stored
uncompressed) is ${(zipBytes / 1e6).toFixed(1)} MB and took ${s(zipMs)} from the click to the download (written on the page's main thread).

Frame time of the animated crowd (mean requestAnimationFrame interval over 4 s; posing = FK of the two frames around
the playback time for every agent into preallocated buffers, the blend, and the bone matrices or line ends; render call = CPU time of
\`renderer.render()\`, the software rasterizer's work shows in the frame interval). 200 and 500 agents replay the 50
generated motions, newly placed. Joints: one Points cloud. Bones: "solid", one InstancedMesh of 4-sided cylinders (one
instance per bone of every agent); "lines", one LineSegments. The page shows ${auto === 'lines' ? 'lines here, because the WebGL renderer is a software one' : 'solid bones here'}
(the "Solid bones" box switches). No shadows unless noted.

| agents | bones | frame (ms) | fps | posing (ms) | posing share | render call (ms) |
|---|---|---|---|---|---|---|
${[50, 200, 500].flatMap((n) => [row(n, 'lines', f.lines[n]), row(n, 'solid', f.mesh[n])]).join('\n')}
${row(200, 'solid, shadows', shadow200)}

Goal "200 agents at 60 fps or better on a desktop browser": this machine has no GPU; on its software renderer 200 agents
reach ${fps(f.lines[200])} fps with line bones and ${fps(f.mesh[200])} fps with solid instanced bones (SwiftShader pays per instance:
${f.mesh[200].frameMs.toFixed(0)} ms for ${200 * m.skeleton.parents.length + 200 * m.skeleton.end_sites.length - 200} bone instances). Posing 200 agents takes ${f.mesh[200].poseMs.toFixed(2)} ms of each frame (${pct(f.mesh[200])}), 500 agents
${f.mesh[500].poseMs.toFixed(2)} ms: the page's own CPU work fits a 16.7 ms frame; the rest is the rasterizer's. A hardware-accelerated
browser was not available to measure.
`;
console.log(body);
writeSection(SECTION, body);

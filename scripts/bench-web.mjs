/**
 * npm run bench:web: how fast the web app samples, beside Python onnxruntime on the same model
 * and machine; writes the "## Web (browser)" section of docs/benchmarks.md.
 *
 * usage: node scripts/bench-web.mjs [--no-build] [--repeats N] [--out docs/benchmarks.md]
 * Browser: the production build in headless Debian Chromium (tests/browser/server.mjs,
 * cross-origin isolated, so ORT's WASM backend uses navigator.hardwareConcurrency threads),
 * driven through the app's own form; playback paused so the viewer does not draw meanwhile.
 * Reported: the worker's sampling loop (every network call and sampler step; sampleMs) and
 * click-to-result (wallMs, which adds decoding, transfer and drawing the list). Python:
 * trainer.learn.sample.sample_features with trainer.learn.sample.OnnxNet at the same thread count,
 * the same noise, sampler and frames. Each cell is the median of --repeats runs (1000-step rows: one run).
 * HERD_MODELS=folder benchmarks another models folder (index.json + model folders).
 */
import { spawnSync } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { join, resolve } from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS_LIST, ROOT, serve } from '../tests/browser/server.mjs';
import { writeSection } from './doc-section.mjs';

const SECTION = '## Web (browser)';
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const repeats = Number(opt('--repeats', '3'));
const out = resolve(opt('--out', join(ROOT, 'docs', 'benchmarks.md')));
const SECONDS = 10;
const CASES = [
  { name: `1 variation, ${SECONDS} s, 50 steps (respaced)`, n: 1, steps: 50, mode: 'ddim', repeats },
  { name: `1 variation, ${SECONDS} s, all 1000 steps (ancestral)`, n: 1, steps: 1000, mode: 'ancestral', repeats: 1 },
  { name: `16 variations in one batch, ${SECONDS} s, 50 steps`, n: 16, steps: 50, mode: 'ddim', repeats: 1 },
];

const median = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)];
const log = (s) => process.stderr.write(`${s}\n`);

function run(cmd, argv) {
  const r = spawnSync(cmd, argv, { cwd: ROOT, encoding: 'utf8', stdio: ['ignore', 'pipe', 'inherit'], maxBuffer: 64 << 20 });
  if (r.status !== 0) throw new Error(`${cmd} ${argv.join(' ')} exited ${r.status}`);
  return r.stdout;
}

if (!args.includes('--no-build')) {
  log('[bench] vite build');
  run('npx', ['vite', 'build', '--logLevel', 'warn']);
}
if (!existsSync('/usr/bin/chromium')) run('bash', ['scripts/ensure-chromium.sh']);

// ---- browser --------------------------------------------------------------------------------
const server = await serve();
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: CHROMIUM_ARGS_LIST });
let page;
/** Open the app (query: '' for its defaults, or '?threads=N'), wait for the model, pause playback. */
async function openApp(query) {
  if (page) await page.close();
  page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  page.on('pageerror', (e) => log(`[page error] ${e.message}`));
  await page.goto(`${server.url}${query}`);
  await page.waitForFunction(() => ['ready', 'error'].includes(window.__herd?.status), null, { timeout: 120_000 });
  if ((await page.evaluate(() => window.__herd.status)) !== 'ready') throw new Error(`the app did not open its model: ${await page.innerText('#errors')}`);
  await page.click('#play'); // pause: measure the sampler, not the software rasterizer
  return page.evaluate(() => ({ ...window.__herd.info, model: window.__herd.model, ua: navigator.userAgent, cores: navigator.hardwareConcurrency }));
}
const load0 = loadavg()[0];
const info = await openApp('');
const index = await (await page.request.get(`${server.url}models/index.json`)).json();
const modelDir = join(process.env.HERD_MODELS ? resolve(process.env.HERD_MODELS) : join(ROOT, 'dist', 'models'), index.default);
const manifest = JSON.parse(readFileSync(join(modelDir, 'manifest.json'), 'utf8'));
// Row 4: the model's calibrated default (manifest sampling.sampler and sampling.steps, trainer/learn/calibrate_steps.py).
const calibrated = { mode: manifest.sampling?.sampler ?? 'ddim', steps: manifest.sampling?.steps ?? 50 };
CASES.push({ name: `1 variation, ${SECONDS} s, ${calibrated.steps} ${calibrated.mode} calls (the model's calibrated default)`, n: 1, ...calibrated, repeats });
// Rows 5 and 6: edits of the same length at the same settings (issue 18), through the Edit panel.
// In-between: 2 s of the clip, 6 s generated, 2 s of the clip; extension: a 4-s variation with 6 s
// generated after it. Python: the same masks on the clip (its first 4 s for the extension).
const EDGE = 2, GAP = 6, BASE = SECONDS - GAP;
CASES.push({ name: `in-between, ${SECONDS} s: ${EDGE} s of the clip, ${GAP} s generated, ${EDGE} s of the clip (row 4's settings)`, n: 1, ...calibrated, repeats, edit: 'inbetween' });
CASES.push({ name: `extension, ${SECONDS} s: a ${BASE}-s variation and ${GAP} s generated after it (row 4's settings)`, n: 1, ...calibrated, repeats, edit: 'extend' });

/** Press a button and wait for the new result; returns window.__herd.lastTimings. */
async function pressAndWait(button) {
  await page.evaluate(() => { window.__before = window.__herd.lastTimings; });
  await page.click(button);
  await page.waitForFunction(() => (window.__herd.status === 'ready' && window.__herd.lastTimings !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 600_000, polling: 200 });
  const t = await page.evaluate(() => window.__herd.lastTimings);
  if (!t || !(await page.locator('#errors').isHidden())) throw new Error(`generation failed: ${await page.innerText('#errors')}`);
  await page.click('#play'); // a new result starts playback; pause again
  return t;
}

/** An edit case (rows 5 and 6): the Edit panel filled, Generate edit pressed. */
async function editRun(c, seed) {
  const ft = manifest.frame_time, f = (s) => String(Number((s - ft).toFixed(6)));
  await page.fill('#n-variations', String(c.n));
  await page.selectOption('#mode', c.mode);
  if (c.mode !== 'distilled') await page.fill('#steps', String(c.steps)); // the student runs only its own steps
  await page.fill('#seed', String(seed));
  await page.selectOption('#edit-kind', c.edit);
  if (c.edit === 'inbetween') {
    await page.selectOption('#edit-source', '0'); // the training clip
    for (const [id, v] of [['ib-a0', '0'], ['ib-a1', f(EDGE)], ['ib-b0', String(2 * EDGE)], ['ib-b1', f(3 * EDGE)], ['ib-gap', String(GAP)]]) await page.fill(`#${id}`, v);
  } else {
    await page.fill('#length', String(BASE));
    await pressAndWait('#generate'); // the variation to extend (not timed)
    await page.selectOption('#edit-source', '1');
    await page.fill('#ext-before', '0');
    await page.fill('#ext-after', String(GAP));
  }
  const t = await pressAndWait('#edit-generate');
  if (t.params.frames !== Math.round(SECONDS / ft)) throw new Error(`the ${c.edit} is ${t.params.frames} frames, expected ${Math.round(SECONDS / ft)}`);
  return t;
}

async function browserRun(c, seed) {
  if (c.edit) return editRun(c, seed);
  await page.fill('#n-variations', String(c.n));
  await page.fill('#length', String(SECONDS));
  await page.selectOption('#mode', c.mode);
  if (c.mode !== 'ancestral' && c.mode !== 'distilled') await page.fill('#steps', String(c.steps));
  await page.fill('#seed', String(seed));
  if (await page.isEnabled('#takes')) await page.fill('#takes', String(c.takes ?? 1)); // one take, as the Python side draws, unless the case says (a model without its clip has one)
  await page.evaluate(() => { window.__before = window.__herd.lastTimings; });
  await page.click('#generate');
  await page.waitForFunction(() => (window.__herd.status === 'ready' && window.__herd.lastTimings !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 600_000, polling: 200 });
  const t = await page.evaluate(() => window.__herd.lastTimings);
  if (!t || t === null) throw new Error(`generation failed: ${await page.innerText('#errors')}`);
  await page.click('#play'); // a new result starts playback; pause again
  return t;
}

/** Cold: the first generation after the page opened; then warm-up runs; then each case. */
async function browserCases(cases, threadsLabel) {
  log(`[bench] browser (${info.model}, ${threadsLabel}): first generation and warm-up`);
  const cold = await browserRun(CASES[0], 98);
  for (let i = 0; i < 2; i++) await browserRun(CASES[0], 97 - i);
  const res = [];
  for (const c of cases) {
    const runs = [];
    for (let r = 0; r < c.repeats; r++) {
      log(`[bench] browser ${threadsLabel}: ${c.name}, run ${r + 1}/${c.repeats}`);
      runs.push(await browserRun(c, r + 1));
    }
    res.push({ sample: median(runs.map((t) => t.sampleMs)) / 1000, wall: median(runs.map((t) => t.wallMs)) / 1000, net: median(runs.map((t) => t.netMs)) / 1000,
      judge: median(runs.map((t) => t.takesMs)) / 1000, calls: runs[0].netCalls, takes: runs[0].takes });
  }
  return { cold: cold.sampleMs / 1000, res };
}
// The page's defaults: row 4's settings with the model's takes (manifest sampling.takes, core/takes.ts), what a
// user waits for on Generate; browser only (the Python rows draw one take).
const TAKES = { name: 'the page\'s defaults', n: 1, ...calibrated, repeats, takes: manifest.sampling?.takes ?? 1 };
const web = await browserCases([...CASES, TAKES], `${info.threads} thread${info.threads > 1 ? 's' : ''}`);
const defaults = web.res.pop();
const moreThreads = Math.max(2, info.cores);
let webMore = null;
if (moreThreads !== info.threads) {
  const i2 = await openApp(`?threads=${moreThreads}`);
  webMore = { threads: i2.threads, ...(await browserCases([CASES[0]], `${i2.threads} threads`)) };
}
await browser.close();
await server.close();

// ---- Python onnxruntime ---------------------------------------------------------------------
const py = `
import json, sys, time
import onnxruntime
sys.path.insert(0, ".")
from trainer.learn.manifest import load_model_dir
import numpy as np
from trainer.learn.inpaint import Inpaint, keep_mask
from trainer.learn.sample import network_for, sample_features
m, onnx = load_model_dir(sys.argv[1])
C, ft = m["features"]["num_channels"], m["frame_time"]
clip = np.fromfile(sys.argv[1] + "/" + m["clip"]["features"], dtype=np.float32).reshape(C, -1)
threads, frames, cases = int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4])
nets = {}  # the network each sampler runs: the student for "distilled", else the model's own
net = lambda mode: nets.setdefault(mode, network_for(sys.argv[1], m, mode, threads))  # noqa: E731
sample_features(m, net("ddim"), 1, frames, steps=5, seed=99)  # warm-up
res = []
for c in cases:
    ts = []
    for r in range(c["repeats"]):
        t0 = time.perf_counter()
        inpaint = None
        if c.get("pieces"):  # rows 5 and 6: the edit's mask on the clip, made inside the timing as the page does
            x_known, mask = keep_mask(clip, c["pieces"], ft, frames)
            inpaint = Inpaint.for_batch(x_known, mask, c["n"])
        sample_features(m, net(c["mode"]), c["n"], frames, steps=c["steps"], seed=r + 1, mode=c["mode"], inpaint=inpaint)
        ts.append(time.perf_counter() - t0)
    res.append(sorted(ts)[len(ts) // 2])
print(json.dumps({"seconds": res, "ort": onnxruntime.__version__}))
`;
const frames = Math.round(SECONDS / manifest.frame_time);
const pyThreads = [info.threads, webMore?.threads].filter((v, i, a) => v && a.indexOf(v) === i);
const python = {};
for (const th of pyThreads) {
  log(`[bench] Python onnxruntime, ${th} thread${th > 1 ? 's' : ''}`);
  const ft = manifest.frame_time, end = (s) => Number((s - ft).toFixed(6));
  const pieces = { inbetween: [[0, end(EDGE), 0], [2 * EDGE, end(3 * EDGE), EDGE + GAP]], extend: [[0, end(BASE), 0]] };
  const cases = CASES.map((c) => (c.edit ? { ...c, pieces: pieces[c.edit] } : c));
  python[th] = JSON.parse(run(join(ROOT, '.venv', 'bin', 'python'), ['-c', py, modelDir, String(th), String(frames), JSON.stringify(cases)]));
}

// ---- report ---------------------------------------------------------------------------------
const chrome = (info.ua.match(/Chrome\/([\d.]+)/) || [])[1] ?? '?';
const ortWeb = JSON.parse(readFileSync(join(ROOT, 'node_modules', 'onnxruntime-web', 'package.json'), 'utf8')).version;
const f2 = (s) => s.toFixed(2);
const th = info.threads, P = python[th].seconds;
const pl = (n) => `${n} thread${n > 1 ? 's' : ''}`;
const other = webMore ? python[webMore.threads].seconds : null;
const rows = CASES.map((c, i) =>
  `| ${c.name} | ${f2(web.res[i].sample)} | ${f2(web.res[i].net)} | ${f2(web.res[i].wall)} | ${f2(P[i])} |${other ? ` ${f2(other[i])} |` : ''} ${(web.res[i].sample / P[i]).toFixed(2)}x |`);
const ratio = web.res.map((w, i) => w.sample / P[i]);
const body = `Measured by \`npm run bench:web\` (scripts/bench-web.mjs) on ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: ${cpus().length} CPU cores (${cpus()[0]?.model ?? '?'}), no GPU, 1-minute load average ${load0.toFixed(1)} at the start and ${loadavg()[0].toFixed(1)} at the end (other work on the machine slows every number here).
Model \`${info.model}\`${process.env.HERD_MODELS ? ` from HERD_MODELS=${process.env.HERD_MODELS}, not the bundled one,` : ' (the bundled default)'} (${manifest.model.parameters.toLocaleString('en')} parameters, ${manifest.features.num_channels} feature channels, ${manifest.skeleton.names.length} joints); ${SECONDS} s = ${frames} frames at ${(1 / manifest.frame_time).toFixed(1)} fps.
Browser: headless Chromium ${chrome}, onnxruntime-web ${ortWeb}, WASM backend in the app's Web Worker, ${pl(th)} (the app's default on this machine; page cross-origin isolated: ${info.crossOriginIsolated}), driven through the page's own form with playback paused, after the app's load-time warm-up and 2 more warm-up generations.
Python: onnxruntime ${python[th].ort} CPU, trainer.learn.sample.sample_features with trainer.learn.sample.OnnxNet (same sampler, noise and frames), after one warm-up.
Seconds, one take per variation ("Takes" 1). "sampling": the worker's whole sampling loop; "in session.run": its network calls; "click to result": adds decoding, transfer and the page update. Median of ${repeats} runs for rows 1, 4, 5 and 6, one run for the others. Rows 5 and 6 are edits (issue 18, the page's Edit panel: an inpainting mask applied after every network call) at row 4's settings and length; the extension's 4-s variation is generated before the timed run.

| case | browser sampling | in session.run | click to result | Python ORT, ${pl(th)} |${other ? ` Python ORT, ${pl(webMore.threads)} |` : ''} browser / Python (${pl(th)}) |
|---|---|---|---|---|${other ? '---|' : ''}---|
${rows.join('\n')}

- The first generation after the page opened (before V8 tiered the WASM code up): ${f2(web.cold)} s for row 1.
- Per variation in the 16-batch: browser ${f2(web.res[2].sample / 16)} s, Python ${f2(P[2] / 16)} s (one alone: ${f2(web.res[0].sample)} s / ${f2(P[0])} s).
${webMore ? `- Row 1 with ${pl(webMore.threads)} in the browser: ${f2(webMore.res[0].sample)} s (first generation ${f2(webMore.cold)} s); Python with ${pl(webMore.threads)}: ${f2(other[0])} s.\n` : ''}- Goal "one ${SECONDS}-second variation with 50 steps in <= 1 s": ${web.res[0].sample <= 1 ? 'met' : 'not met'} (${f2(web.res[0].sample)} s).
- Goal "one ${SECONDS}-second variation at the calibrated count in <= 0.15 s" (issue 16): ${web.res[3].sample <= 0.15 ? 'met' : 'not met'} (${f2(web.res[3].sample)} s with ${calibrated.steps} ${calibrated.mode} calls, against ${f2(web.res[0].sample)} s with 50 DDIM steps in the same run).
- The page's defaults, row 4's settings with the model's ${defaults.takes} takes (each variation drawn ${defaults.takes} times and one kept, core/takes.ts; the rows above draw one): ${defaults.calls} network calls, browser sampling ${f2(defaults.sample)} s, judging the takes against the clip ${f2(defaults.judge)} s, click to result ${f2(defaults.wall)} s.
- Edits cost what a variation costs (issue 18): network calls ${web.res.slice(3).map((r) => r.calls).join(', ')} for rows 4, 5 and 6; browser sampling ${web.res.slice(3).map((r) => f2(r.sample)).join(', ')} s.
- Goal "browser no more than 2x slower than Python onnxruntime": ${ratio.every((r) => r <= 2) ? 'met' : 'not met'} (${ratio.map((r) => `${r.toFixed(2)}x`).join(', ')} for the ${ratio.length} rows, same thread count).
`;
console.log(body);

writeSection(out, SECTION, body);
log(`[bench] wrote ${out}`);

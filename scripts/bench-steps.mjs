/**
 * node scripts/bench-steps.mjs: the crowd at the model's calibrated sampler and steps against the
 * crowd as it was (8 DDIM steps), in one run; writes the "## Crowd: calibrated steps" section of
 * docs/benchmarks.md (issue 16).
 *
 * usage: node scripts/bench-steps.mjs [--no-build] [--short] [--out docs/benchmarks.md]
 * (--short: only the first and the "now" rows)
 * For each setting, a fresh crowd page (the production build in headless Chromium,
 * tests/browser/server.mjs) generates 50 and then 200 agents of 10 s each (seamless loops, the
 * page's default closeness, i.e. the model's calibrated variety, seed 1), click to last agent
 * shown (window.__crowd.lastRun.wallMs), after a warm-up crowd of 8 on the same page. "before": crowd.html?sampler=ddim with 8 steps; "now":
 * crowd.html with its defaults (manifest sampling.sampler and sampling.steps). The 2 CPU cores
 * of this machine are shared with other work; the load average is reported.
 */
import { cpus } from 'node:os';
import { join, resolve } from 'node:path';
import { ROOT } from '../tests/browser/server.mjs';
import { load, startBrowser } from './bench-common.mjs';
import { openCrowd as open, generate as generateCrowd } from './crowd-page.mjs';
import { writeSection } from './doc-section.mjs';

const SECTION = '## Crowd: calibrated steps';
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const out = resolve(opt('--out', join(ROOT, 'docs', 'benchmarks.md')));
const SECONDS = 10;
const log = (s) => process.stderr.write(`${s}\n`);
const f1 = (ms) => (ms / 1000).toFixed(1);

const { server, browser, loadBefore } = await startBrowser(args);
const openCrowd = (query) => open(browser, server, query, log);
const generate = (page, count) => generateCrowd(page, count, SECONDS);

const index = await (await fetch(`${server.url}models/index.json`)).json();
const manifest = await (await fetch(`${server.url}models/${index.default}/manifest.json`)).json();
const distilled = manifest.sampling?.sampler === 'distilled';
// One worker with 2 threads was the crowd's engine until the worker pool (runtime/pool.ts).
const settings = [
  { label: 'before issue 16: DDIM, 8 steps, 1 worker', query: '?sampler=ddim&workers=1&threads=2', steps: 8 },
  ...(distilled ? [{ label: 'the solver\'s calibrated count, the worker pool', query: '?sampler=dpmpp2m', steps: manifest.sampling.solver?.steps ?? 50 }] // the solver's calibrated count (manifest sampling.solver)
    : [{ label: 'the calibrated default, 1 worker', query: '?workers=1&threads=2' }]),
  { label: 'now: the calibrated default, the worker pool', query: '', now: true },
  { label: 'the calibrated default, the worker pool, batches of 8', query: '?batch=8' },
].filter((s) => !args.includes('--short') || s.now || s.label.startsWith('before'));
const rows = [];
for (const s of settings) {
  const page = await openCrowd(s.query);
  if (s.steps) await page.fill('#steps', String(s.steps));
  const steps = Number(await page.inputValue('#steps')), closeness = Number(await page.inputValue('#closeness'));
  const info = await page.innerText('#model-info');
  await generate(page, 8); // warm-up: V8 tiers the WASM code up only after it ran a while
  const res = {};
  for (const n of [50, 200]) {
    const r = await generate(page, n);
    res[n] = r;
    log(`[bench-steps] ${s.label}: ${n} agents, ${steps} steps: ${(r.wallMs / 1000).toFixed(1)} s, ${r.netCalls} network calls in ${r.batches} batches; ` +
      `workers: sampling ${f1(r.times.sampleMs)} s (session.run ${f1(r.times.netMs)} s), decoding ${f1(r.times.decodeMs)} s, locking ${f1(r.times.lockMs)} s; page: arrivals ${f1(r.times.arriveMs)} s`);
  }
  const sampler = (await page.innerText('#gen-info')).match(/batches, \d+ (\w+) steps/)?.[1] ?? '?';
  const engine = info.match(/ONNX Runtime wasm, ([^.;]*)/)?.[1] ?? '?';
  rows.push({ ...s, steps, closeness, sampler, res, info, engine });
  await page.close();
}
await browser.close();
await server.close();

const before = rows[0], now = rows.find((r) => r.now);
const body = `Measured by \`node scripts/bench-steps.mjs\` on ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: ${cpus().length} CPU cores (${cpus()[0]?.model ?? '?'}), no GPU, load average ${loadBefore} (1 / 5 / 15 min) at the start and ${load()} at the end; other work shares the cores.
Model: ${now.info.split(';')[0]}. Agents of ${SECONDS} s, seamless loops, closeness ${now.closeness} (the model's calibrated variety), seed 1; click to last agent shown, every setting in this one run, each on a fresh page after a warm-up crowd of 8. "worker pool": the crowd's default, one sampling worker per core (runtime/pool.ts), batches run side by side.

| setting | ONNX Runtime | sampler | steps | 50 agents (s) | network calls | 200 agents (s) | network calls |
|---|---|---|---|---|---|---|---|
${rows.map((r) => `| ${r.label} | ${r.engine} | ${r.sampler} | ${r.steps} | ${f1(r.res[50].wallMs)} | ${r.res[50].netCalls} | ${f1(r.res[200].wallMs)} | ${r.res[200].netCalls} |`).join('\n')}

Where the 200-agent runs' time went: summed over batches, the workers' sampling loops (of which inside
ONNX Runtime's session.run), their decoding and their foot locking ("Lock feet" is on by default), and
the page's handling of each arriving agent (placing it; on the main thread); with several workers the
sums exceed the wall time. "per agent and call": session.run time over agents x network calls per agent.

| setting | wall (s) | sampling (s) | in session.run (s) | per agent and call (ms) | decoding (s) | foot locking (s) | page: arrivals (s) |
|---|---|---|---|---|---|---|---|
${rows.map((r) => { const x = r.res[200], t = x.times, perAgent = x.netCalls / x.batches; return `| ${r.label} | ${f1(x.wallMs)} | ${f1(t.sampleMs)} | ${f1(t.netMs)} | ${(t.netMs / (200 * perAgent)).toFixed(1)} | ${f1(t.decodeMs)} | ${f1(t.lockMs)} | ${f1(t.arriveMs)} |`; }).join('\n')}

- Goal "50 agents of ${SECONDS} s at full quality in <= 4 s": ${now.res[50].wallMs <= 4000 ? 'met' : 'not met'} (${f1(now.res[50].wallMs)} s; ${f1(before.res[50].wallMs)} s before).
- Goal "200 agents in <= 15 s": ${now.res[200].wallMs <= 15000 ? 'met' : 'not met'} (${f1(now.res[200].wallMs)} s; ${f1(before.res[200].wallMs)} s before).
- Full quality: the calibrated count keeps the model's samples within tolerance of 50-step DDIM (docs/steps.md); 8 DDIM steps do not on the bundled spider.
`;
console.log(body);
writeSection(out, SECTION, body);
log(`[bench-steps] wrote ${out}`);

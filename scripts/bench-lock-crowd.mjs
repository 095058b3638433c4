/**
 * node scripts/bench-lock-crowd.mjs: what "Lock feet" costs the crowd, as the user waits for it: the
 * same crowd generated with the toggle off and on, alternating on one page, click to last agent shown
 * (window.__crowd.lastRun.wallMs); writes the "## Foot locking in the crowd" section of
 * docs/benchmarks.md (issue 17's goal: locking costs at most 10 % of generating).
 *
 * usage: node scripts/bench-lock-crowd.mjs [--no-build] [--rounds N] [--out docs/benchmarks.md]
 * A round generates 200 agents of 10 s (seamless loops, the page's defaults otherwise, seed 1)
 * with the toggle off and with it on, in turn (off first in odd rounds, on first in even ones), and
 * the same for 50 agents, after a warm-up crowd of 8. With the toggle off the page locks nothing.
 */
import { cpus } from 'node:os';
import { join, resolve } from 'node:path';
import { ROOT } from '../tests/browser/server.mjs';
import { load, median, startBrowser } from './bench-common.mjs';
import { generate, openCrowd } from './crowd-page.mjs';
import { writeSection } from './doc-section.mjs';

const SECTION = '## Foot locking in the crowd';
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const out = resolve(opt('--out', join(ROOT, 'docs', 'benchmarks.md')));
const rounds = Number(opt('--rounds', '3'));
const SECONDS = 10;
const log = (s) => process.stderr.write(`${s}\n`);
const f2 = (ms) => (ms / 1000).toFixed(2);

const { server, browser, loadBefore } = await startBrowser(args);
const page = await openCrowd(browser, server, '', log);
const info = await page.innerText('#model-info');
await generate(page, 8, SECONDS, true); // warm-up: V8 tiers the WASM code (and the locking code) up
const runs = { 50: { off: [], on: [] }, 200: { off: [], on: [] } };
let summary = '';
for (let r = 0; r < rounds; r++) {
  for (const n of [200, 50]) {
    for (const on of r % 2 ? [true, false] : [false, true]) {
      const res = await generate(page, n, SECONDS, on);
      runs[n][on ? 'on' : 'off'].push(res);
      if (on && n === 200) summary = (await page.innerText('#gen-info')).replace(/^.*\)\. /, '');
      log(`[bench-lock-crowd] round ${r + 1}, ${n} agents, Lock feet ${on ? 'on' : 'off'}: ${f2(res.wallMs)} s (workers: locking ${f2(res.times.lockMs)} s; page: arrivals ${f2(res.times.arriveMs)} s)`);
    }
  }
}
await browser.close();
await server.close();

const rows = [200, 50].map((n) => {
  const off = runs[n].off.map((x) => x.wallMs), on = runs[n].on.map((x) => x.wallMs);
  const arrOff = runs[n].off.map((x) => x.times.arriveMs), arrOn = runs[n].on.map((x) => x.times.arriveMs);
  const lockOn = runs[n].on.map((x) => x.times.lockMs), genOn = runs[n].on.map((x) => x.times.sampleMs + x.times.decodeMs);
  const work = median(runs[n].on.map((x) => x.times.lockMs / (x.times.sampleMs + x.times.decodeMs)));
  const share = (median(on) - median(off)) / median(off);
  return { n, off, on, arrOff, arrOn, lockOn, genOn, work, share };
});
const range = (a) => `${f2(Math.min(...a))} to ${f2(Math.max(...a))}`;
const body = `Measured by \`node scripts/bench-lock-crowd.mjs\` on ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: ${cpus().length} CPU cores (${cpus()[0]?.model ?? '?'}), no GPU, load average ${loadBefore} (1 / 5 / 15 min) at the start and ${load()} at the end; other work shares the cores.
Model: ${info.split(';')[0]}. The crowd page's defaults (the calibrated sampler and variety, the worker pool), agents of ${SECONDS} s, seamless loops, seed 1, on one page after a warm-up crowd of 8; ${rounds} rounds, each generating the crowd with "Lock feet" off and on in turn. Click to last agent shown; "workers: locking": the sampling workers' time locking the feet of the motions they generated (summed over batches; they lock while the toggle is on and the clip's feet are known); "arrivals": the page's main-thread time handling the arriving agents (placing them, locking them when no worker did). With the toggle off nothing is locked. "workers: generating": the same workers' sampling and decoding in the same runs; "share of the workers' time": locking over generating, run by run (median), a number the machine's speed changes less than the wall times (both parts run on the same cores at the same time).

| agents | Lock feet off (s) | Lock feet on (s) | median off | median on | wall: locking's share | workers: locking, on (s) | workers: generating, on (s) | share of the workers' time | arrivals off (s) | arrivals on (s) |
|---|---|---|---|---|---|---|---|---|---|---|
${rows.map((r) => `| ${r.n} | ${range(r.off)} | ${range(r.on)} | ${f2(median(r.off))} | ${f2(median(r.on))} | ${(100 * r.share).toFixed(0)} % | ${f2(median(r.lockOn))} | ${f2(median(r.genOn))} | ${(100 * r.work).toFixed(1)} % | ${f2(median(r.arrOff))} | ${f2(median(r.arrOn))} |`).join('\n')}

The page's line after the last 200-agent run with the toggle on: "${summary}"

- Goal "locking a ${SECONDS}-s motion costs at most 10 % of generating it in the browser" (the crowd): as wall time (medians) ${rows.map((r) => `${r.n} agents ${(100 * r.share).toFixed(0)} % (${r.share <= 0.1 ? 'met' : 'not met'})`).join(', ')}; as the workers' time ${rows.map((r) => `${r.n} agents ${(100 * r.work).toFixed(1)} % (${r.work <= 0.1 ? 'met' : 'not met'})`).join(', ')}.
`;
console.log(body);
writeSection(out, SECTION, body);
log(`[bench-lock-crowd] wrote ${out}`);

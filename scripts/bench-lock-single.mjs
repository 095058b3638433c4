/**
 * node scripts/bench-lock-single.mjs: what "Lock feet" costs the single view, as the user waits for
 * it: one variation of 10 s at the page's defaults (the model's calibrated sampler and variety),
 * generated again and again on one page; for each run the click to the motion's arrival
 * (window.__herd.lastTimings.wallMs: sampling, decoding and transfer in the worker) and the page's
 * locking of it afterwards (lastTimings.pageLockMs); writes the "## Foot locking in the single view"
 * section of docs/benchmarks.md (issue 17's goal: locking costs at most 10 % of generating).
 *
 * usage: node scripts/bench-lock-single.mjs [--no-build] [--runs N] [--query ?threads=N] [--out docs/benchmarks.md]
 * Runs N (default 15) generations with seeds 1..N after 3 warm-up runs (V8 tiers the WASM code and
 * the locking code up); playback paused so that drawing does not share the measured time.
 */
import { cpus } from 'node:os';
import { join, resolve } from 'node:path';
import { ROOT } from '../tests/browser/server.mjs';
import { load, median, startBrowser } from './bench-common.mjs';
import { writeSection } from './doc-section.mjs';

const SECTION = '## Foot locking in the single view';
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : dflt; };
const out = resolve(opt('--out', join(ROOT, 'docs', 'benchmarks.md')));
const runs = Number(opt('--runs', '15'));
const query = opt('--query', ''); // e.g. ?threads=1
const SECONDS = 10;
const log = (s) => process.stderr.write(`${s}\n`);
const quartiles = (a) => { const s = [...a].sort((x, y) => x - y); return [s[Math.floor((s.length - 1) / 4)], s[Math.ceil(3 * (s.length - 1) / 4)]]; };

const { server, browser, loadBefore } = await startBrowser(args);
const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
page.on('pageerror', (e) => log(`[page error] ${e.message}`));
await page.goto(`${server.url}${query}`);
await page.waitForFunction(() => ['ready', 'error'].includes(window.__herd?.status), null, { timeout: 120_000 });
if ((await page.evaluate(() => window.__herd.status)) !== 'ready') throw new Error(`the app did not open its model: ${await page.innerText('#errors')}`);
const info = await page.innerText('#model-info');
await page.click('#play'); // pause
await page.fill('#n-variations', '1');
await page.fill('#length', String(SECONDS));
await page.setChecked('#lock-feet', true);

/** One generation with `seed`; returns window.__herd.lastTimings. */
async function once(seed) {
  await page.fill('#seed', String(seed));
  await page.evaluate(() => { window.__before = window.__herd.lastTimings; });
  await page.click('#generate');
  await page.waitForFunction(() => (window.__herd.status === 'ready' && window.__herd.lastTimings !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 300_000, polling: 100 });
  if (!(await page.locator('#errors').isHidden())) throw new Error(`generation failed: ${await page.innerText('#errors')}`);
  const t = await page.evaluate(() => window.__herd.lastTimings);
  await page.click('#play'); // a new result starts playback; pause again
  return t;
}
for (let i = 0; i < 3; i++) await once(90 + i);
const res = [];
for (let s = 1; s <= runs; s++) {
  const t = await once(s);
  res.push(t);
  log(`[bench-lock-single] seed ${s}: ${t.wallMs.toFixed(0)} ms to arrive, locked in ${t.pageLockMs.toFixed(1)} ms (${(100 * t.pageLockMs / t.wallMs).toFixed(1)} %)`);
}
const line = (await page.innerText('#gen-info')).replace(/^.*\)\. /, '');
const variety = Number(await page.inputValue('#variety')) / 100;
await browser.close();
await server.close();

const wall = res.map((t) => t.wallMs), lock = res.map((t) => t.pageLockMs), share = res.map((t) => t.pageLockMs / t.wallMs);
const p = res[0].params, ms = (v) => `${v.toFixed(1)} ms`, pct = (v) => `${(100 * v).toFixed(1)} %`;
const [w1, w3] = quartiles(wall), [l1, l3] = quartiles(lock), [s1, s3] = quartiles(share);
const body = `Measured by \`node scripts/bench-lock-single.mjs\` on ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: ${cpus().length} CPU cores (${cpus()[0]?.model ?? '?'}), no GPU, headless Chromium, load average ${loadBefore} (1 / 5 / 15 min) at the start and ${load()} at the end; other work shares the cores.
Model: ${info.split(';')[0]}. The single view's defaults (${p.mode}, ${res[0].netCalls} network calls, variety ${variety}), 1 variation of ${SECONDS} s, "Lock feet" on, seeds 1 to ${runs} on one page after 3 warm-up runs, playback paused. Generating: click to the motion's arrival on the page (the worker's sampling, decoding and transfer: lastTimings.wallMs); locking: the page's locking of it right after (lastTimings.pageLockMs, shared/FOOTLOCK.md); share: locking over generating, run by run.

| | median | quartiles (25 % / 75 %) | range |
|---|---|---|---|
| generating (click to arrival) | ${ms(median(wall))} | ${ms(w1)} / ${ms(w3)} | ${ms(Math.min(...wall))} to ${ms(Math.max(...wall))} |
| locking on the page | ${ms(median(lock))} | ${ms(l1)} / ${ms(l3)} | ${ms(Math.min(...lock))} to ${ms(Math.max(...lock))} |
| locking's share | ${pct(median(share))} | ${pct(s1)} / ${pct(s3)} | ${pct(Math.min(...share))} to ${pct(Math.max(...share))} |

The page's line after the last run: "${line}"

- Goal "locking a ${SECONDS}-s motion costs at most 10 % of generating it in the browser" (one variation): median share ${pct(median(share))} (${median(share) <= 0.1 ? 'met' : 'not met'}); ${share.filter((v) => v <= 0.1).length} of ${runs} runs within 10 %.
`;
console.log(body);
writeSection(out, SECTION, body);
log(`[bench-lock-single] wrote ${out}`);

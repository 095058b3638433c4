/**
 * The crowd page (web/crowd.html) end to end in headless Chromium, on the production build and
 * the bundled default model: a crowd of 50 generates with one progress bar and animates, the
 * agents do not overlap, a click selects an agent (detail panel), a regeneration replaces just
 * that agent, and the downloaded zip holds one BVH per agent that the trainer reads with the
 * training skeleton, each with its placement baked into the root. Then what a new user needs
 * around that: the shared transport, camera presets, hide / solo, the agent panel and the
 * errors in view at laptop sizes, Space after a click, and model files dropped on the page.
 */
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';

/** Open crowd.html and wait for its default model. */
export async function openCrowd(ctx) {
  const page = await ctx.newPage();
  const res = await page.goto(`${ctx.url}crowd.html`);
  if (!res.ok()) throw new Error(`crowd.html: HTTP ${res.status()}; the build has no crowd page (vite.config.ts must list web/crowd.html in build.rollupOptions.input)`);
  await page.waitForFunction(() => ['ready', 'error'].includes(window.__crowd?.status), null, { timeout: 60_000 });
  const status = await page.evaluate(() => window.__crowd.status);
  if (status !== 'ready') throw new Error(`the crowd page did not open its default model: ${await page.innerText('#errors')}`);
  return page;
}

/** Fill the crowd form, press Generate crowd and wait until every agent is there; returns __crowd.lastRun. */
export async function generateCrowd(page, { count = 50, min = 2, max = 4, steps = 4, seed = 3, loop = true, closeness = 0, takes = 1 } = {}) {
  await page.fill('#count', String(count));
  if (await page.isEnabled('#takes')) await page.fill('#takes', String(takes));
  await page.fill('#min-length', String(min));
  await page.fill('#max-length', String(max));
  await page.fill('#steps', String(steps));
  await page.fill('#seed', String(seed));
  await page.setChecked('#loop', loop);
  await page.fill('#closeness', String(closeness));
  await page.evaluate(() => { window.__before = window.__crowd.lastRun; window.__seen = []; });
  // Record the progress bar while it runs: one bar for the whole crowd, rising to 1.
  await page.evaluate(() => {
    const bar = document.getElementById('progress-bar');
    const tick = () => { window.__seen.push([bar.value, window.__crowd.shown]); if (window.__crowd.lastRun === window.__before && document.getElementById('errors').hidden) setTimeout(tick, 50); };
    setTimeout(tick, 0);
  });
  await page.click('#generate');
  await page.waitForFunction(() => (window.__crowd.status === 'ready' && window.__crowd.lastRun !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 120_000 });
  const errors = await page.evaluate(() => (document.getElementById('errors').hidden ? '' : document.getElementById('errors').innerText));
  assert.equal(errors, '', 'the page shows an error after Generate crowd');
  return page.evaluate(() => window.__crowd.lastRun);
}

function overlaps(placements) {
  const centre = (p) => [p.a + Math.cos(p.heading) * p.ca - Math.sin(p.heading) * p.cb, p.b + Math.sin(p.heading) * p.ca + Math.cos(p.heading) * p.cb];
  for (let i = 0; i < placements.length; i++) {
    for (let j = i + 1; j < placements.length; j++) {
      const [xi, yi] = centre(placements[i]), [xj, yj] = centre(placements[j]);
      if (Math.hypot(xi - xj, yi - yj) < placements[i].radius + placements[j].radius - 1e-6) return `${placements[i].index} and ${placements[j].index}`;
    }
  }
  return null;
}

/** An agent whose root is on screen and at least `gap` px from every other agent's root. */
export async function lonelyAgent(page, gap = 40, skip = -1) {
  return page.evaluate(([gap, skip]) => {
    const c = window.__crowd, pts = [];
    for (let i = 0; i < c.count; i++) pts.push(c.screenOf(i));
    const canvas = document.querySelector('#viewport canvas').getBoundingClientRect();
    for (let i = 0; i < pts.length; i++) {
      if (i === skip) continue;
      const [x, y] = pts[i];
      if (x < canvas.left + 20 || x > canvas.right - 20 || y < canvas.top + 20 || y > canvas.bottom - 20) continue;
      if (pts.every((q, j) => j === i || Math.hypot(q[0] - x, q[1] - y) > gap)) return { i, x, y };
    }
    return null;
  }, [gap, skip]);
}

/** The default model's manifest and its folder's URL. */
async function defaultModel(page, url) {
  const index = await (await page.request.get(`${url}models/index.json`)).json();
  const folder = `${url}models/${index.default}/`;
  return { folder, manifest: await (await page.request.get(`${folder}manifest.json`)).json() };
}

/** Whether the element's box lies inside the window. */
async function inWindow(page, selector) {
  const box = await page.locator(selector).boundingBox();
  const { width, height } = page.viewportSize();
  return box && box.x >= 0 && box.y >= 0 && box.x + box.width <= width + 0.5 && box.y + box.height <= height + 0.5
    ? true : `${selector} at ${JSON.stringify(box)}, window ${width}x${height}`;
}

/** Ids that occur more than once on the page. */
const repeatedIds = (page) => page.evaluate(() => {
  const seen = new Map();
  for (const el of document.querySelectorAll('[id]')) seen.set(el.id, (seen.get(el.id) ?? 0) + 1);
  return [...seen].filter(([, n]) => n > 1).map(([id]) => id);
});

const transport = (page) => page.evaluate(() => window.__crowd.transport());

/** Press a key with the focus on the page itself (not on a control). */
async function key(page, k) {
  await page.evaluate(() => document.activeElement?.blur());
  await page.keyboard.press(k);
}

const PY_CHECK = `
import json, os, sys, tempfile, zipfile
sys.path.insert(0, '.')
from trainer.motion.bvh import read_bvh
m = json.load(open(sys.argv[2]))
z = zipfile.ZipFile(sys.argv[1])
assert z.testzip() is None, 'a CRC-32 in the zip does not match its data'
folder = tempfile.mkdtemp(dir=sys.argv[3])
z.extractall(folder)
names = z.namelist()
pl = json.loads(z.read('placements.json'))
out = {'files': len(names), 'bvh': 0, 'same_skeleton': 0, 'root_on_placement': 0, 'agents': len(pl['agents'])}
ia, ib = pl['ground_axes']
for a in pl['agents']:
    mo = read_bvh(os.path.join(folder, a['file']))
    out['bvh'] += 1
    sk = mo.skeleton
    if list(sk.names) == m['skeleton']['names'] and [int(p) for p in sk.parents] == m['skeleton']['parents']:
        out['same_skeleton'] += 1
    chans = m['skeleton']['channels'][0]
    xyz = {c[0]: mo.data[0, k] for k, c in enumerate(chans) if c.endswith('position')}
    p = [xyz.get('X', 0.0), xyz.get('Y', 0.0), xyz.get('Z', 0.0)]
    if abs(p[ia] - a['position'][ia]) < 1e-3 and abs(p[ib] - a['position'][ib]) < 1e-3:
        out['root_on_placement'] += 1
infos = z.infolist()
out['deflated'] = all(i.compress_type == zipfile.ZIP_DEFLATED for i in infos)
out['ratio'] = round(sum(i.file_size for i in infos) / max(1, sum(i.compress_size for i in infos)), 2)
print(json.dumps(out))
`;

export const tests = [
  {
    name: 'crowd of 50: one progress bar, animates, no overlaps, click selects, zip of BVHs on the training skeleton',
    async run(ctx) {
      const page = await openCrowd(ctx);
      const run = await generateCrowd(page, { count: 50, min: 2, max: 4, steps: 4, seed: 3 });
      assert.equal(run.count, 50);
      assert.equal(await page.evaluate(() => window.__crowd.shown), 50);
      for (const s of run.seconds) assert.ok(s >= 2 - 0.05 && s <= 4 + 0.05, `an agent of ${s} s, the range was 2 to 4 s`);
      const seen = await page.evaluate(() => window.__seen);
      for (let k = 1; k < seen.length; k++) assert.ok(seen[k][0] >= seen[k - 1][0] - 1e-9, 'the progress bar went backwards');
      assert.ok(seen.some(([v, n]) => v > 0 && v < 1 && n > 0 && n < 50), 'agents appear while the rest are still being generated');
      assert.equal(await page.evaluate(() => document.getElementById('progress-bar').value), 1);
      assert.equal(overlaps(await page.evaluate(() => window.__crowd.placements())), null, 'two agents overlap');

      const canvas = page.locator('#viewport canvas');
      const a = await canvas.screenshot();
      await page.waitForTimeout(400);
      const b = await canvas.screenshot();
      assert.ok(!a.equals(b), 'two screenshots 0.4 s apart are identical: the crowd does not animate');
      // The other bone style (solid instanced cylinders or lines) animates too.
      const solid = await page.isChecked('#solid-bones');
      await page.setChecked('#solid-bones', !solid);
      const c = await canvas.screenshot();
      await page.waitForTimeout(400);
      assert.ok(!c.equals(await canvas.screenshot()), `with solid bones ${!solid ? 'on' : 'off'} the crowd does not animate`);
      await page.setChecked('#solid-bones', solid);

      // Pause, then click an agent that stands apart on screen: it is selected and shown in the panel.
      await page.click('#play');
      const target = await lonelyAgent(page);
      assert.ok(target, 'no agent stands apart on screen to click');
      await page.mouse.click(target.x, target.y);
      assert.equal(await page.evaluate(() => window.__crowd.selected), target.i, 'the click did not select the agent under it');
      assert.ok(await page.isVisible('#agent-section'));
      assert.match(await page.innerText('#agent-title'), new RegExp(`#${target.i}$`));

      // Regenerate it: only that agent changes (new seed), the crowd stays 50.
      const before = await page.evaluate((i) => window.__crowd.placements().find((p) => p.index === i), target.i);
      await page.click('#agent-regenerate');
      await page.waitForFunction(() => window.__crowd.status === 'ready', null, { timeout: 60_000 });
      const info = await page.innerText('#agent-info');
      assert.ok(!/seed 3, variant/.test(info), `the regenerated agent still has the crowd's seed: ${info}`);
      assert.equal(await page.evaluate(() => window.__crowd.shown), 50);
      assert.equal(overlaps(await page.evaluate(() => window.__crowd.placements())), null, 'the regenerated agent overlaps another');
      assert.ok(before, 'the selected agent had a placement');

      // One agent as BVH, and the whole crowd as a zip, read back by the trainer.
      const [one] = await Promise.all([page.waitForEvent('download'), page.click('#agent-download')]);
      assert.match(one.suggestedFilename(), new RegExp(`_agent${String(target.i).padStart(2, '0')}_seed\\d+_v0_\\d+\\.\\ds_loop\\.bvh$`));
      const [zip] = await Promise.all([page.waitForEvent('download'), page.click('#download-zip')]);
      const zipPath = join(ctx.tmp, zip.suggestedFilename());
      await zip.saveAs(zipPath);
      const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
      const manifest = await (await page.request.get(`${ctx.url}models/${index.default}/manifest.json`)).json();
      const mPath = join(ctx.tmp, 'crowd-manifest.json');
      writeFileSync(mPath, JSON.stringify(manifest));
      const res = JSON.parse(ctx.python(['-c', PY_CHECK, zipPath, mPath, ctx.tmp]));
      const { ratio, ...counts } = res;
      assert.deepEqual(counts, { files: 51, bvh: 50, same_skeleton: 50, root_on_placement: 50, agents: 50, deflated: true });
      assert.ok(ratio > 1.5, `the crowd zip is not compressed: ${ratio}x`);
      if (process.env.HERD_DEBUG) console.log('crowd zip: uncompressed / compressed', ratio);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'closeness and steps start at the model\'s calibrated defaults and takes at one; a seed gives the same crowd; closeness starts from the noised clip and runs only the steps below t0',
    async run(ctx) {
      const page = await openCrowd(ctx);
      const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
      const manifest = await (await page.request.get(`${ctx.url}models/${index.default}/manifest.json`)).json();
      assert.equal(Number(await page.inputValue('#closeness')), Math.round((1 - manifest.sampling.variety) * 100),
        'closeness = 1 - the calibrated variety');
      assert.match(await page.innerText('#closeness-text'), /from the clip noised to step/);
      assert.equal(Number(await page.inputValue('#steps')), manifest.sampling.steps, 'the crowd starts at the calibrated steps');
      assert.equal(Number(await page.inputValue('#takes')), 1, 'the crowd starts at one take per agent, whatever the model\'s sampling.takes');
      assert.ok((manifest.sampling.takes ?? 1) > 1, 'the bundled model calibrates more takes than the crowd starts at');
      const full = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 0 });
      assert.equal(full.netCalls, full.batches * 8);
      // A seed gives the same crowd: the same placements again.
      const placed = await page.evaluate(() => window.__crowd.placements());
      await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 0 });
      assert.deepEqual(await page.evaluate(() => window.__crowd.placements()), placed);
      // Agents of several lengths come in several batches, which the two workers may finish in either
      // order: they are placed in index order all the same.
      await generateCrowd(page, { count: 6, min: 2, max: 3, steps: 2, seed: 9 });
      const mixed = await page.evaluate(() => window.__crowd.placements());
      await generateCrowd(page, { count: 6, min: 2, max: 3, steps: 2, seed: 9 });
      assert.deepEqual(await page.evaluate(() => window.__crowd.placements()), mixed);
      const near = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 90 });
      assert.equal(near.closeness, 0.9);
      // t0 = 10 + 989 * 0.1 = 109: DDIM (and a distilled student at its own 8 steps) runs the start
      // step plus the respaced entries below it (only t = 0 of 8); DPM-Solver++(2M) (the calibrated
      // sampler, or what a distilled model runs at another count than its student's) its 8 calls from t0 down.
      const sampler = manifest.sampling.sampler ?? 'ddim';
      const mode = sampler === 'distilled' && manifest.model.student.steps !== 8 ? 'dpmpp2m' : sampler;
      assert.equal(near.netCalls, near.batches * (mode === 'dpmpp2m' ? 8 : 2));
      assert.match(await page.innerText('#gen-info'), /from the clip at step 109/);
      assert.equal(await page.evaluate(() => window.__crowd.shown), 4);
      // Two takes per agent make twice the calls, and the info line says so.
      const two = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 0, takes: 2 });
      assert.equal(two.takes, 2);
      assert.equal(two.netCalls, 2 * full.netCalls, 'two takes per agent make twice the network calls');
      assert.match(await page.innerText('#gen-info'), /each the kept one of 2 takes/);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'Lock feet: the workers lock the agents while it is on, nothing is locked while it is off, and turning it on locks those generated without it',
    async run(ctx) {
      const page = await openCrowd(ctx);
      assert.equal(await page.isChecked('#lock-feet'), true, 'Lock feet is on by default');
      const on = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 2, seed: 7 });
      assert.ok(on.times.lockMs > 0, 'the workers locked nothing with Lock feet on');
      assert.equal(await page.evaluate(() => window.__crowd.locked()), 4);
      assert.match(await page.innerText('#gen-info'), /Lock feet: \d+ feet, planted on \d+% of their frames \(4 of 4 motions\)\./);
      await page.setChecked('#lock-feet', false);
      assert.equal(await page.evaluate(() => window.__crowd.locked()), 0, 'turned off, the agents are drawn as generated');
      const off = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 2, seed: 8 });
      assert.equal(off.times.lockMs, 0, 'the workers locked feet with Lock feet off');
      assert.equal(await page.evaluate(() => window.__crowd.locked()), 0);
      assert.doesNotMatch(await page.innerText('#gen-info'), /Lock feet/);
      await page.setChecked('#lock-feet', true);
      assert.equal(await page.evaluate(() => window.__crowd.locked()), 4, 'turned on, the agents generated without it are locked');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'at 1280x800: unique ids, the agent panel in view, hide / solo / show all, Space after BVH, transport, frame all and presets',
    async run(ctx) {
      const page = await openCrowd(ctx);
      await page.setViewportSize({ width: 1280, height: 800 });
      assert.deepEqual(await repeatedIds(page), [], 'an id repeats on the crowd page');
      const { manifest } = await defaultModel(page, ctx.url);
      const ft = manifest.frame_time;
      const run = await generateCrowd(page, { count: 8, min: 2, max: 4, steps: 2, seed: 3 });

      // A click on an agent opens its panel, detail viewer included, inside the window, also
      // when another agent's panel was open and the side panel scrolled down to the crowd form.
      await page.click('#play');
      const target = await lonelyAgent(page);
      assert.ok(target, 'no agent stands apart on screen to click');
      const other = await lonelyAgent(page, 40, target.i);
      for (const a of other ? [other, target] : [target]) {
        await page.evaluate(() => { document.getElementById('panel').scrollTop = 10_000; });
        await page.mouse.click(a.x, a.y);
        assert.equal(await page.evaluate(() => window.__crowd.selected), a.i);
        assert.equal(await inWindow(page, '#agent-section'), true);
        assert.equal(await inWindow(page, '#detail-view'), true);
      }

      // Hide it, solo it, show all.
      await page.click('#agent-hide');
      assert.deepEqual(await page.evaluate(() => window.__crowd.hidden()), [target.i]);
      assert.equal(await page.evaluate((i) => window.__crowd.screenOf(i), target.i), null, 'a hidden agent is still on the stage');
      assert.equal(await page.innerText('#agent-hide'), 'Show');
      assert.ok(await page.isVisible('#show-all'));
      await page.click('#agent-solo');
      const others = [...Array(8).keys()].filter((k) => k !== target.i);
      assert.deepEqual(await page.evaluate(() => window.__crowd.hidden()), others);
      assert.ok(await page.evaluate((i) => window.__crowd.screenOf(i) !== null, target.i), 'the soloed agent is not shown');
      await page.click('#show-all');
      assert.deepEqual(await page.evaluate(() => window.__crowd.hidden()), []);
      assert.ok(!(await page.isVisible('#show-all')));

      // Space after clicking BVH plays or pauses; it does not download the file again.
      let downloads = 0;
      page.on('download', () => downloads++);
      const wasPlaying = (await transport(page)).playing;
      await Promise.all([page.waitForEvent('download'), page.click('#agent-download')]);
      await page.keyboard.press('Space');
      await page.waitForTimeout(700);
      assert.equal((await transport(page)).playing, !wasPlaying, 'Space after the BVH button did not play / pause');
      assert.equal(downloads, 1, 'Space after the BVH button downloaded it again');

      // The timeline is the longest agent's; frame numbers, stepping, scrubbing, speed, fps.
      const longest = Math.max(...run.seconds);
      let tr = await transport(page);
      assert.equal(tr.frames, Math.round(longest / ft), `the timeline has ${tr.frames} frames, the longest agent ${longest} s`);
      await page.waitForTimeout(1200);
      assert.match(await page.innerText('#fps-text'), /^\d+ fps$/);
      if ((await transport(page)).playing) await key(page, 'Space');
      await key(page, 'Home');
      await key(page, 'ArrowRight');
      await key(page, 'Shift+ArrowRight');
      tr = await transport(page);
      assert.equal(tr.playing, false);
      assert.equal(tr.frame, 11);
      await page.waitForFunction(() => /^frame 11 \//.test(document.getElementById('time-text').textContent), null, { timeout: 5000 });
      await key(page, 'End');
      assert.equal((await transport(page)).frame, tr.frames - 1);
      await key(page, 'ArrowLeft');
      assert.equal((await transport(page)).frame, tr.frames - 2);
      await key(page, 'Space');
      assert.equal((await transport(page)).playing, true);
      await page.fill('#scrub', '0.5');
      tr = await transport(page);
      assert.equal(tr.playing, false, 'scrubbing did not pause');
      assert.ok(Math.abs(tr.time - tr.duration / 2) < 1e-6, `scrubbed to ${tr.time} of ${tr.duration} s`);
      await page.selectOption('#speed', '2');
      assert.equal((await transport(page)).speed, 2);

      // Camera presets and Frame all (button and F): every shown agent is in view.
      await page.selectOption('#view', 'top');
      const [px, py, pz, tx, ty, tz] = await page.evaluate(() => window.__crowd.camera());
      assert.ok(py - ty > 10 * (Math.abs(px - tx) + Math.abs(pz - tz)), `the top view does not look down: ${[px, py, pz, tx, ty, tz]}`);
      await page.selectOption('#view', 'front');
      await page.click('#frame-all');
      await page.waitForTimeout(600);
      const framed = await page.evaluate(() => window.__crowd.camera());
      const canvas = await page.locator('#viewport canvas').boundingBox();
      for (let i = 0; i < 8; i++) {
        const [x, y] = await page.evaluate((i) => window.__crowd.screenOf(i), i);
        assert.ok(x > canvas.x && x < canvas.x + canvas.width && y > canvas.y && y < canvas.y + canvas.height, `agent ${i} is outside the view after Frame all`);
      }
      await page.mouse.move(canvas.x + canvas.width / 2, canvas.y + canvas.height / 2);
      await page.mouse.wheel(0, -600);
      await page.waitForTimeout(600);
      const zoomed = await page.evaluate(() => window.__crowd.camera());
      assert.ok(zoomed.some((v, k) => Math.abs(v - framed[k]) > 1e-3), 'the wheel did not move the camera');
      await key(page, 'f');
      await page.waitForTimeout(600);
      const again = await page.evaluate(() => window.__crowd.camera());
      for (let k = 0; k < 6; k++) assert.ok(Math.abs(again[k] - framed[k]) < 1e-3 * (1 + Math.abs(framed[k])), `F framed differently: ${again} vs ${framed}`);
      assert.deepEqual(await repeatedIds(page), []);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'errors in view at 1280x800 and 1024x700, a refused run clears the old status; dropped model files open, a BVH alone is explained',
    async run(ctx) {
      const page = await openCrowd(ctx);
      await generateCrowd(page, { count: 2, min: 2, max: 2, steps: 2, seed: 1 });
      for (const [width, height] of [[1280, 800], [1024, 700]]) {
        await page.setViewportSize({ width, height });
        await page.fill('#count', '501');
        await page.click('#generate');
        await page.waitForFunction(() => !document.getElementById('errors').hidden, null, { timeout: 5000 });
        assert.equal(await inWindow(page, '#errors'), true, `at ${width}x${height}`);
        const text = await page.innerText('#errors');
        assert.equal(text.split('Check the crowd settings').length - 1, 1, `the headline is not said once: ${text}`);
        assert.match(text, /Agents: 501 is outside 1 to 500/);
        assert.ok(!(await page.isVisible('#progress')), 'the previous run\'s "done" is still shown after a refused run');
        assert.equal(await page.innerText('#gen-info'), '');
        assert.equal(await page.evaluate(() => window.__crowd.status), 'ready');
        await page.fill('#count', '2');
      }

      // A whole model folder, picked: the page reads the files it uses and ignores the checkpoint.
      const { folder, manifest } = await defaultModel(page, ctx.url);
      const dir = join(ctx.tmp, 'crowd-drop');
      mkdirSync(dir, { recursive: true });
      const files = { 'manifest.json': JSON.stringify({ ...manifest, name: 'dropped-model' }), 'checkpoint.pt': 'not a model' };
      const networks = [manifest.model.file, ...(manifest.model.student ? [manifest.model.student.file] : [])]; // the model and its distilled student
      for (const f of [...networks, manifest.clip.bvh, manifest.clip.features]) files[f] = await (await page.request.get(`${folder}${f}`)).body();
      for (const [name, data] of Object.entries(files)) writeFileSync(join(dir, name), data);
      await page.setInputFiles('#file-input', Object.keys(files).map((f) => join(dir, f)));
      await page.waitForFunction(() => window.__crowd.status === 'ready' && window.__crowd.model === 'dropped-model', null, { timeout: 60_000 });
      assert.equal(await page.evaluate(() => document.getElementById('errors').hidden), true, await page.innerText('#errors'));
      assert.deepEqual(await page.evaluate(() => window.__crowd.files.ignored), ['checkpoint.pt']);
      assert.equal((await page.evaluate(() => window.__crowd.files.used)).length, 3 + networks.length);
      assert.match(await page.innerText('#model-info'), /^dropped-model:.*ignored checkpoint\.pt/);
      assert.equal(await page.isDisabled('#closeness'), false, 'the dropped clip features were not used');
      const run = await generateCrowd(page, { count: 2, min: 2, max: 2, steps: 2, seed: 1 });
      assert.equal(run.count, 2);

      // A BVH alone fails in the page, explained, and the dropped model stays open.
      await page.setInputFiles('#file-input', [join(dir, manifest.clip.bvh)]);
      await page.waitForFunction(() => !document.getElementById('errors').hidden && window.__crowd.status === 'ready', null, { timeout: 30_000 });
      const text = await page.innerText('#errors');
      assert.match(text, /not a model: train it first/);
      assert.match(text, /npm run train/);
      assert.equal(await inWindow(page, '#errors'), true);
      assert.equal(await page.evaluate(() => window.__crowd.model), 'dropped-model');
      assert.match(await page.innerText('#model-info'), /^dropped-model:/);
      assert.equal(await page.isDisabled('#generate'), false);
      assert.deepEqual(page.problems, []);
    },
  },
];

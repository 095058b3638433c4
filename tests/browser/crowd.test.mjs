/**
 * The crowd page (web/crowd.html) end to end in headless Chromium, on the production build and
 * the bundled default model: a crowd of 50 generates with one progress bar and animates, the
 * agents do not overlap, a click selects an agent (detail panel), a regeneration replaces just
 * that agent, and the downloaded zip holds one BVH per agent that the trainer reads with the
 * training skeleton, each with its placement baked into the root.
 */
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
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
export async function generateCrowd(page, { count = 50, min = 2, max = 4, steps = 4, seed = 3, loop = true, closeness = 0 } = {}) {
  await page.fill('#count', String(count));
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
async function lonelyAgent(page, gap = 40) {
  return page.evaluate((gap) => {
    const c = window.__crowd, pts = [];
    for (let i = 0; i < c.count; i++) pts.push(c.screenOf(i));
    const canvas = document.querySelector('#viewport canvas').getBoundingClientRect();
    for (let i = 0; i < pts.length; i++) {
      const [x, y] = pts[i];
      if (x < canvas.left + 20 || x > canvas.right - 20 || y < canvas.top + 20 || y > canvas.bottom - 20) continue;
      if (pts.every((q, j) => j === i || Math.hypot(q[0] - x, q[1] - y) > gap)) return { i, x, y };
    }
    return null;
  }, gap);
}

const PY_CHECK = `
import json, os, sys, tempfile, zipfile
sys.path.insert(0, '.')
from trainer.bvh import read_bvh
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
      assert.deepEqual(res, { files: 51, bvh: 50, same_skeleton: 50, root_on_placement: 50, agents: 50 });
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'a seed gives the same crowd; closeness to the original starts from the noised clip and runs only the steps below t0',
    async run(ctx) {
      const page = await openCrowd(ctx);
      const full = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 0 });
      assert.equal(full.netCalls, full.batches * 8);
      // A seed gives the same crowd: the same placements again.
      const placed = await page.evaluate(() => window.__crowd.placements());
      await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 0 });
      assert.deepEqual(await page.evaluate(() => window.__crowd.placements()), placed);
      const near = await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 8, seed: 5, loop: false, closeness: 90 });
      assert.equal(near.closeness, 0.9);
      // t0 = 10 + 989 * 0.1 = 109: the start step plus the respaced entries below it (only t = 0 of 8).
      assert.equal(near.netCalls, near.batches * 2);
      assert.match(await page.innerText('#gen-info'), /from the clip at step 109/);
      assert.equal(await page.evaluate(() => window.__crowd.shown), 4);
      assert.deepEqual(page.problems, []);
    },
  },
];

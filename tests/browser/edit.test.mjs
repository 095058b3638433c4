/**
 * The Edit panel of the single view driven as a user does (issue 18): in-between, extend,
 * keyframes, body parts, paths, bad requests and endless playback. Every edit's downloaded BVH is
 * read back by the trainer (edit_check.py) and its kept frames compared with the source's BVH:
 * root-relative FK within 1e-3 of the skeleton's size (a kept piece is realigned to where the
 * generated part leaves the root, shared/DIFFUSION.md), kept joints' rotations within 1e-4.
 */
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { generate } from './app.test.mjs';

const TOL = 1e-3;
const state = (page, fn, arg) => page.evaluate(fn, arg);

/** Settings for fast runs: one variation, few solver calls. */
async function quickSettings(page, { n = 1, seconds = 4, seed = 1 } = {}) {
  await page.fill('#n-variations', String(n));
  await page.fill('#length', String(seconds));
  await page.selectOption('#mode', 'dpmpp2m');
  await page.fill('#steps', '6');
  await page.fill('#seed', String(seed));
}

/** Choose the edit, set its fields (id -> value; selects by value), press Generate edit and wait. */
async function editGenerate(page, kind, fields = {}, { expectError = false } = {}) {
  await page.selectOption('#edit-kind', kind);
  for (const [id, v] of Object.entries(fields)) {
    const tag = await page.evaluate((i) => document.getElementById(i).tagName, id);
    if (tag === 'SELECT') await page.selectOption(`#${id}`, String(v));
    else await page.fill(`#${id}`, String(v));
  }
  await page.evaluate(() => { window.__before = window.__herd.lastTimings; });
  await page.click('#edit-generate');
  await page.waitForFunction(() => (window.__herd.status === 'ready' && window.__herd.lastTimings !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 120_000 });
  const errors = await page.evaluate(() => (document.getElementById('errors').hidden ? '' : document.getElementById('errors').innerText));
  if (expectError) {
    assert.notEqual(errors, '', `the ${kind} edit was not refused`);
    await page.click('#errors button.close');
    return errors;
  }
  assert.equal(errors, '', `the page shows an error after the ${kind} edit`);
  return page.evaluate(() => window.__herd.lastTimings);
}

/** Download variation i's BVH (0-based) into ctx.tmp; returns the file path. */
async function downloadVariation(ctx, page, i, name) {
  const [d] = await Promise.all([page.waitForEvent('download'), page.locator('#variation-list li.variation button.download').nth(i).click()]);
  const kind = (await state(page, () => window.__herd.edit))?.kind;
  assert.ok(kind ? d.suggestedFilename().endsWith(`_${kind}.bvh`) : /_\d+\.\ds\.bvh$/.test(d.suggestedFilename()), `file name ${d.suggestedFilename()}`);
  const file = join(ctx.tmp, `${name}.bvh`);
  await d.saveAs(file);
  return file;
}

/** The bundled model's manifest and its clip.bvh saved to ctx.tmp. */
async function bundled(ctx, page) {
  const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
  const folder = `${ctx.url}models/${index.default}/`;
  const manifest = await (await page.request.get(`${folder}manifest.json`)).json();
  const clip = join(ctx.tmp, 'clip.bvh');
  writeFileSync(clip, await (await page.request.get(`${folder}${manifest.clip.bvh}`)).body());
  return { manifest, clip };
}

function check(ctx, edited, source, request, tag, up = 1) {
  const file = join(ctx.tmp, `${tag}.json`);
  writeFileSync(file, JSON.stringify({ up, ...request }));
  return JSON.parse(ctx.python(['tests/browser/edit_check.py', edited, source, file]));
}

function assertKept(r, what, frames) {
  if (frames !== undefined) assert.equal(r.frames, frames, `${what}: the download has ${r.frames} frames, expected ${frames}`);
  assert.ok(r.pieces.length > 0);
  for (const p of r.pieces) {
    const where = `${what}: source frames ${p.a}..${p.b} at ${p.o}`;
    if ('max_rotation_diff' in p) assert.ok(p.max_rotation_diff < 1e-4, `${where}: kept rotations differ by ${p.max_rotation_diff}`);
    else {
      assert.ok(p.max_pose_diff < TOL, `${where}: the pose differs by ${p.max_pose_diff} rest sizes`);
      assert.ok(p.max_root_path_diff < TOL, `${where}: the root's path differs by ${p.max_root_path_diff} rest sizes`);
      assert.ok(p.max_height_diff < TOL, `${where}: the root's height differs by ${p.max_height_diff} rest sizes`);
    }
  }
}

const frameOf = (s, ft) => Math.floor(s / ft + 0.5);

/** Subtrees of the given joints, as joint indices. */
function subtree(parents, joints) {
  const inside = new Set(joints);
  parents.forEach((p, j) => { if (inside.has(p)) inside.add(j); });
  return [...inside].sort((a, b) => a - b);
}

/** Click joint j of shown motion i (at the paused frame) on the canvas. */
async function clickJoint(page, i, j) {
  const frame = (await state(page, () => window.__herd.playback())).frame;
  const ndc = await state(page, ([k, f]) => window.__herd.screen(k, f), [i, frame]);
  const box = await page.locator('#viewport canvas').boundingBox();
  await page.mouse.click(box.x + ((ndc[3 * j] + 1) / 2) * box.width, box.y + ((1 - ndc[3 * j + 1]) / 2) * box.height);
}

export const tests = [
  {
    name: 'edit: in-between, extend and keyframes keep the source\'s frames in the downloaded BVH, at the network calls of a plain run',
    async run(ctx) {
      const page = await ctx.openApp();
      const { manifest, clip } = await bundled(ctx, page);
      const ft = manifest.frame_time;
      await quickSettings(page);
      assert.deepEqual(await state(page, () => window.__herd.sources()), ['training clip']);

      // In-between of the training clip: 0..1 s, a 2 s gap, 3..4 s.
      const t = await editGenerate(page, 'inbetween', { 'edit-source': 0, 'ib-a0': 0, 'ib-a1': 1, 'ib-b0': 3, 'ib-b1': 4, 'ib-gap': 2 });
      const nA = frameOf(1, ft) + 1, gap = frameOf(2, ft), a1 = frameOf(3, ft), b1 = frameOf(4, ft);
      const L = nA + gap + (b1 - a1 + 1);
      const edit = await state(page, () => window.__herd.edit);
      assert.equal(edit.kind, 'inbetween');
      assert.equal(edit.ranges.length, 2);
      assert.equal(await page.locator('#fixed-ranges .fixed-range').count(), 2, 'the kept pieces are not marked on the timeline');
      const inbetween = await downloadVariation(ctx, page, 0, 'inbetween');
      assertKept(check(ctx, inbetween, clip, { pieces: [[0, nA - 1, 0], [a1, b1, nA + gap]] }, 'inbetween'), 'in-between', L);
      // The same length unconditioned costs the same network calls.
      const plain = await generate(page, { n: 1, seconds: L * ft, steps: 6, mode: 'dpmpp2m' });
      assert.equal(plain.params.frames, L);
      assert.equal(t.netCalls, plain.netCalls, 'an in-between makes more network calls than a plain variation of its length');
      assert.equal(await page.locator('#fixed-ranges .fixed-range').count(), 0, 'a plain variation still shows fixed ranges');

      // Extend a variation on the page: 0.5 s before, 1 s after.
      const sources = await state(page, () => window.__herd.sources());
      assert.equal(sources.length, 2, `sources: ${sources}`);
      const source = await downloadVariation(ctx, page, 0, 'extend-source');
      const before = frameOf(0.5, ft), after = frameOf(1, ft);
      const te = await editGenerate(page, 'extend', { 'edit-source': 1, 'ext-before': 0.5, 'ext-after': 1 });
      assert.equal(te.params.frames, before + L + after);
      const extended = await downloadVariation(ctx, page, 0, 'extended');
      assertKept(check(ctx, extended, source, { pieces: [[0, L - 1, before]] }, 'extend'), 'extend', before + L + after);

      // Keyframes of the training clip pinned in a 4 s motion.
      await page.fill('#length', '4');
      await editGenerate(page, 'keyframes', { 'edit-source': 0, 'kf-keys': '0.5@0, 1@1.5, 2@3' });
      const keys = await downloadVariation(ctx, page, 0, 'keys');
      const pieces = [[0.5, 0], [1, 1.5], [2, 3]].map(([s, o]) => [frameOf(s, ft), frameOf(s, ft), frameOf(o, ft)]);
      assertKept(check(ctx, keys, clip, { pieces }, 'keys'), 'keyframes', frameOf(4, ft));
      // An inpainted seamless loop is a valid request: the same keyframes, the end flowing into the start.
      await page.click('#seamless');
      const tl = await editGenerate(page, 'keyframes', { 'edit-source': 0, 'kf-keys': '0.5@0, 1@1.5, 2@3' });
      assert.equal(tl.params.loop, true);
      const looped = await downloadVariation(ctx, page, 0, 'keys-loop');
      assertKept(check(ctx, looped, clip, { pieces }, 'keys-loop'), 'looped keyframes', frameOf(4, ft));
      await page.click('#seamless');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'edit: body parts picked on the skeleton, kept from one variation, or combined with the rest of another',
    async run(ctx) {
      const page = await ctx.openApp();
      const { manifest } = await bundled(ctx, page);
      const parents = manifest.skeleton.parents;
      await quickSettings(page, { n: 2, seconds: 3 });
      await generate(page, { n: 2, seconds: 3, steps: 6, mode: 'dpmpp2m' });
      const a = await downloadVariation(ctx, page, 0, 'parts-a');
      // Paused (the Play button toggles, so only if playing), so that the click lands where the joint is drawn.
      if ((await state(page, () => window.__herd.playback())).playing) await page.click('#play');
      await page.waitForFunction(() => !window.__herd.playback().playing);
      await page.keyboard.press('Home');
      await page.waitForFunction(() => window.__herd.playback().frame === 0);
      await page.selectOption('#edit-kind', 'parts');
      // A leg's first joint: a child of the root with a subtree of its own.
      const top = parents.findIndex((p, j) => p === 0 && parents.some((q) => q === j));
      await clickJoint(page, 1, top); // motion 1: the first variation (the clip is motion 0)
      await page.waitForTimeout(100);
      assert.match(await page.innerText('#parts-picked'), new RegExp(`Picked: ${manifest.skeleton.names[top]}`));
      const joints = subtree(parents, [top]);

      // Kept from variation 1, the rest generated: the picked subtree's rotations are variation 1's.
      await editGenerate(page, 'parts', { 'edit-source': 1, 'parts-mode': 'regenerate' });
      const edit = await state(page, () => window.__herd.edit);
      assert.deepEqual(edit.joints, [manifest.skeleton.names[top]]);
      const kept = await downloadVariation(ctx, page, 0, 'parts-kept');
      const F = (await state(page, () => window.__herd.shown)).find((s) => s.kind === 'variation').frames;
      assertKept(check(ctx, kept, a, { pieces: [[0, F - 1, 0]], joints }, 'parts-kept'), 'kept part', F);

      // The picked part of variation 1 with the rest of variation 2: free only where they meet (the
      // top joint and its parent, the root), the rest exactly one or the other.
      const sources = await state(page, () => window.__herd.sources());
      assert.deepEqual(sources, ['training clip', 'parts, seed 1 #1', 'parts, seed 1 #2']);
      const a2 = await downloadVariation(ctx, page, 0, 'parts-a2'), b2 = await downloadVariation(ctx, page, 1, 'parts-b2');
      await editGenerate(page, 'parts', { 'edit-source': 1, 'parts-mode': 'combine', 'parts-other': 2 });
      const both = await downloadVariation(ctx, page, 0, 'parts-both');
      const fromA = joints.filter((j) => j !== top), fromB = parents.map((_, j) => j).filter((j) => j !== 0 && !joints.includes(j));
      assertKept(check(ctx, both, a2, { pieces: [[0, F - 1, 0]], joints: fromA }, 'parts-a'), 'combined, part A', F);
      assertKept(check(ctx, both, b2, { pieces: [[0, F - 1, 0]], joints: fromB }, 'parts-b'), 'combined, rest B', F);
      // the join is harmonized: the top joint is generated, not the part's own rotation
      const top1 = check(ctx, both, a2, { pieces: [[0, F - 1, 0]], joints: [top] }, 'parts-top').pieces[0].max_rotation_diff;
      assert.ok(top1 > 1e-4, `the meeting joint ${manifest.skeleton.names[top]} was kept, not generated`);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'edit: the root walks a straight line, a circle and a path drawn on the ground; poses pinned on the way',
    async run(ctx) {
      const page = await ctx.openApp();
      const { manifest, clip } = await bundled(ctx, page);
      const ft = manifest.frame_time, up = manifest.features.up_axis;
      await quickSettings(page, { seconds: 3 });
      const L = frameOf(3, ft);
      await page.selectOption('#edit-kind', 'path');
      const speed = 0.8;
      const pathOf = async (shape, fields) => {
        const fast = { 'path-shape': shape, 'path-speed': speed, ...fields };
        await editGenerate(page, 'path', fast);
        const u = (await state(page, () => window.__herd.edit)).speed;
        if (fast['path-speed'] !== '') assert.equal(u, Number(fast['path-speed']));
        const edit = await state(page, () => window.__herd.edit);
        assert.equal(edit.kind, 'path');
        const file = await downloadVariation(ctx, page, 0, `path-${shape}`);
        const r = check(ctx, file, file, { up, path: { points: edit.path, speed_per_frame: u * ft, closed: shape === 'circle' } }, `path-${shape}`);
        assert.equal(r.frames, L);
        if (process.env.HERD_DEBUG) console.log(shape, JSON.stringify(r.path), r.rest_size);
        assert.ok(r.path.mean_distance <= 0.05 * r.path.length && r.path.max_distance < 1e-3 * r.rest_size,
          `${shape}: the root is ${r.path.mean_distance} (at most ${r.path.max_distance}) from the path of length ${r.path.length}`);
        return edit;
      };
      // At the clip's own speed (the field left empty): the line is as long as the motion walks.
      const line = await pathOf('line', { 'path-speed': '' });
      assert.ok(Math.abs(line.path[1][1] - line.speed * ft * (L - 1)) < 1e-9 * line.path[1][1] && line.speed > 0);
      await pathOf('circle', { 'path-radius': 20, 'path-speed': '' });
      // A line with two poses of the clip pinned on the way: the root on the path, the poses kept.
      const posed = await pathOf('line', { 'path-speed': '', 'path-keys': '0.5@0.5, 2@2', 'edit-source': 0 });
      assert.deepEqual(posed.ranges.length, 2);
      const posedFile = join(ctx.tmp, 'path-line.bvh');
      const keys = [[0.5, 0.5], [2, 2]].map(([a, o]) => [frameOf(a, ft), frameOf(a, ft), frameOf(o, ft)]);
      assertKept(check(ctx, posedFile, clip, { pieces: keys }, 'path-poses'), 'path with poses', L);
      await page.fill('#path-keys', '');
      // Drawn: press Draw, click points on the ground, Finish.
      await page.click('#play');
      await page.click('#path-draw');
      const box = await page.locator('#viewport canvas').boundingBox();
      for (const [x, y] of [[0.5, 0.75], [0.5, 0.45], [0.75, 0.3]]) await page.mouse.click(box.x + x * box.width, box.y + y * box.height);
      await page.click('#path-draw');
      assert.match(await page.innerText('#path-info'), /Drawn path: 3 points/);
      const drawn = await state(page, () => window.__herd.drawn());
      const length = drawn.slice(1).reduce((sum, p, k) => sum + Math.hypot(p[0] - drawn[k][0], p[1] - drawn[k][1]), 0);
      assert.ok(length > 0, 'the clicks on the ground made no path');
      // Too fast for the drawn path: refused with the lengths in the message; then a speed that fits.
      const tooFast = await editGenerate(page, 'path', { 'path-shape': 'drawn', 'path-speed': (2 * length) / (3 * ft * (L - 1)) * 3 }, { expectError: true });
      assert.match(tooFast, /the path is only [0-9.e-]+ long/);
      const edit = await pathOf('drawn', { 'path-speed': (0.9 * length) / (ft * (L - 1)) });
      assert.equal(edit.path.length, 3);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'edit: bad requests show one clear message in the error panel',
    async run(ctx) {
      const page = await ctx.openApp();
      await quickSettings(page);
      const outside = await editGenerate(page, 'inbetween', { 'edit-source': 0, 'ib-a0': 0, 'ib-a1': 1, 'ib-b0': 3, 'ib-b1': 1000, 'ib-gap': 2 }, { expectError: true });
      assert.match(outside, /Check the edit/);
      assert.match(outside, /piece 2 .*the source has frames 0 to 479/);
      const gap = await editGenerate(page, 'inbetween', { 'ib-b1': 4, 'ib-gap': 0 }, { expectError: true });
      assert.match(gap, /Gap: 0\.00 s is shorter than one frame/);
      await page.fill('#length', '1');
      const short = await editGenerate(page, 'keyframes', { 'kf-keys': '0@0, 1@2' }, { expectError: true });
      assert.match(short, /the output has frames 0 to 29 .*too short for the piece/);
      const points = await editGenerate(page, 'path', { 'path-shape': 'drawn' }, { expectError: true });
      assert.match(points, /the drawn path has 0 points, it needs at least two/);
      const notParts = await editGenerate(page, 'parts', {}, { expectError: true });
      assert.match(notParts, /no joint picked/);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'edit: endless playback keeps appending seconds with the frames so far unchanged',
    async run(ctx) {
      const page = await ctx.openApp();
      await quickSettings(page, { seconds: 3 });
      await page.click('#lock-feet'); // compare the generated frames themselves
      await generate(page, { n: 1, seconds: 3, steps: 6, mode: 'dpmpp2m' });
      const first = await downloadVariation(ctx, page, 0, 'endless-0');
      const F0 = (await state(page, () => window.__herd.shown)).find((s) => s.kind === 'variation').frames;
      await page.click('#endless');
      await page.waitForFunction(() => window.__herd.endless().chunks >= 2 && window.__herd.shown.find((s) => s.kind === 'variation').frames > 0, null, { timeout: 90_000 });
      await page.waitForFunction((f) => window.__herd.shown.find((s) => s.kind === 'variation').frames > f + 100, F0, { timeout: 90_000 });
      await page.click('#endless');
      const grown = await downloadVariation(ctx, page, 0, 'endless-1');
      const r = check(ctx, grown, first, { pieces: [[0, F0 - 1, 0]] }, 'endless');
      assert.ok(r.frames > F0 + 100, `endless playback grew the motion to ${r.frames} frames only`);
      assertKept(r, 'the frames before endless playback');
      assert.equal(await state(page, () => window.__herd.endless().on), false);
      // A chunk that cannot run (a setting made unusable meanwhile) stops it with the reason in the error panel.
      await page.fill('#steps', '0');
      await page.click('#endless');
      await page.waitForFunction(() => !document.getElementById('errors').hidden, null, { timeout: 60_000 });
      assert.match(await page.innerText('#errors'), /Endless playback stopped[\s\S]*Steps: 0 is outside 1 to/);
      assert.equal(await page.isChecked('#endless'), false);
      assert.deepEqual(page.problems, []);
    },
  },
];

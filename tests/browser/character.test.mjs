/**
 * The user's character in the single view: the bundled model's own character is shown by
 * default; a character dropped alone (tests/fixtures/character-spider.glb: mixed bone names, its
 * own bone axes and units, a turned and scaled armature, one joint missing) replaces it without
 * replacing the model, the page says which joint it lacks, and every matched bone stands on its
 * joint of the drawn motion (the clip and each variation, within 1e-4 of the body's size) at
 * several frames; files that are not characters, or whose bones match no joint, are explained in
 * the error panel naming the file, and the shown character stays; a .gltf opens with its .bin
 * dropped beside it, and alone says what it lacks; an FBX (tests/fixtures/character-spider.fbx)
 * plays on the joints too.
 */
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { generate } from './app.test.mjs';

const state = (page, fn, arg) => page.evaluate(fn, arg);
const character = (page) => state(page, () => {
  const c = window.__herd.character();
  return c && { ...c, bones: undefined, drawn: c.drawn() };
});
/** Wait until the copies of the character drawn are `want` (one boolean per shown motion; the page draws them at its next frame). */
async function expectDrawn(page, want, why) {
  const ok = await page.waitForFunction((w) => JSON.stringify(window.__herd.character().drawn()) === w, JSON.stringify(want), { timeout: 10_000 }).then(() => true, () => false);
  assert.ok(ok, `${why}: drawn ${JSON.stringify(await state(page, () => window.__herd.character().drawn()))}, expected ${JSON.stringify(want)}`);
}

/** Drop files by the picker and wait until the page has taken them (the character changed or an error shows). */
async function dropFiles(page, paths) {
  const before = (await character(page))?.name ?? null;
  await state(page, () => { document.getElementById('errors').hidden = true; });
  await page.setInputFiles('#file-input', paths);
  await page.waitForFunction((b) => (window.__herd.character()?.name ?? null) !== b || !document.getElementById('errors').hidden, before, { timeout: 30_000 });
}

/** Every matched bone of the character on every shown motion stands on its drawn joint (within
 *  1e-4 of the body's size at that frame) at the first, a third and the last frame. */
async function bonesOnJoints(page, shown, matched) {
  for (let i = 0; i < shown; i++) {
    const frames = await state(page, ([k]) => window.__herd.shown[k].frames, [i]);
    for (const f of [0, Math.floor(frames / 3), frames - 1]) {
      const [bones, pts] = await state(page, ([k, g]) => [window.__herd.character().bones(k, g), window.__herd.displayed(k, g)], [i, f]);
      const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
      pts.forEach((v, n) => { lo[n % 3] = Math.min(lo[n % 3], v); hi[n % 3] = Math.max(hi[n % 3], v); });
      const size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
      let worst = 0;
      bones.forEach((b, j) => { if (b) worst = Math.max(worst, Math.hypot(b[0] - pts[3 * j], b[1] - pts[3 * j + 1], b[2] - pts[3 * j + 2])); });
      assert.ok(worst <= 1e-4 * size, `motion ${i} frame ${f}: a bone is ${worst} from its joint (body size ${size})`);
      assert.equal(bones.filter((b) => b).length, matched);
    }
  }
}

export const tests = [
  {
    name: 'the model\'s character by default; a dropped character plays every motion on its joints, the model stays',
    async run(ctx) {
      const page = await ctx.openApp();
      let c = await character(page);
      assert.ok(c, 'the bundled model has a character.glb: it is shown');
      assert.equal(c.from, 'model');
      assert.equal(c.matched, c.joints, `the bundled character lacks joints: ${c.missing}`);
      assert.equal(c.show, 'body');
      const model = await state(page, () => window.__herd.model);
      await generate(page, { n: 2, seconds: 2, steps: 5 });
      const shown = await state(page, () => window.__herd.shown.length);

      await dropFiles(page, [join(ctx.root, 'tests/fixtures/character-spider.glb')]);
      assert.equal(await page.isHidden('#errors'), true, await page.innerText('#errors'));
      c = await character(page);
      assert.equal(c.name, 'character-spider.glb');
      assert.equal(c.from, 'dropped');
      assert.equal(c.matched, c.joints - 1);
      assert.equal(c.missing.length, 1);
      assert.equal(await state(page, () => window.__herd.model), model, 'dropping a character replaced the model');
      assert.equal(await state(page, () => window.__herd.shown.length), shown, 'dropping a character dropped motions');
      const info = await page.innerText('#character-info');
      assert.ok(info.includes(`${c.joints - 1} of ${c.joints} joints have a bone; no bone for ${c.missing[0]}`), info);

      await bonesOnJoints(page, shown, c.joints - 1);
      // One copy per shown motion, hidden with its motion; sticks only hides them all.
      await expectDrawn(page, Array(shown).fill(true), 'one copy per shown motion');
      await page.click('#variation-list li.variation >> nth=0 >> button.visibility');
      await expectDrawn(page, Array.from({ length: shown }, (_, i) => i !== 1), 'the hidden variation keeps its character drawn');
      await page.click('#variation-list li.variation >> nth=0 >> button.visibility');
      await page.selectOption('#character-show', 'sticks');
      assert.equal((await character(page)).show, 'sticks');
      await expectDrawn(page, Array(shown).fill(false), 'sticks only still draws characters');
      await page.selectOption('#character-show', 'body');
      await expectDrawn(page, Array(shown).fill(true), 'back to the character');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'a file that is not a character, one whose bones match no joint, and a broken one are explained naming the file',
    async run(ctx) {
      const page = await ctx.openApp();
      const before = await character(page);
      const cases = [
        ['tests/fixtures/character-static.glb', /Could not use the dropped character: character-static\.glb is not a character: it has no skinned mesh/],
        ['tests/fixtures/character-nomatch.glb', /none of the \d+ bones of character-nomatch\.glb matches a joint of the model's skeleton[^]*bones: Bone\.?000, Bone\.?001/],
      ];
      const broken = join(ctx.tmp, 'broken.fbx');
      writeFileSync(broken, '; FBX 7.4.0 project file\nthis is not FBX\n');
      cases.push([broken, /broken\.fbx could not be read as FBX/]);
      for (const [path, re] of cases) {
        await dropFiles(page, [path.startsWith('/') ? path : join(ctx.root, path)]);
        const text = await page.innerText('#errors');
        assert.match(text, re);
        assert.equal((await character(page))?.name, before?.name, `a refused file changed the character (${path})`);
        assert.equal(await state(page, () => window.__herd.status), 'ready');
      }
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'a .gltf with its .bin dropped together opens, and without the .bin is explained; an FBX plays on the joints',
    async run(ctx) {
      const page = await ctx.openApp();
      // The fixture GLB split into a glTF JSON and its binary buffer, referenced by name.
      const glb = readFileSync(join(ctx.root, 'tests/fixtures/character-spider.glb'));
      const jsonLen = glb.readUInt32LE(12), binAt = 20 + jsonLen;
      const json = JSON.parse(glb.subarray(20, binAt).toString('utf8'));
      json.buffers[0].uri = 'spider-body.bin';
      const gltf = join(ctx.tmp, 'spider.gltf'), bin = join(ctx.tmp, 'spider-body.bin');
      writeFileSync(gltf, JSON.stringify(json));
      writeFileSync(bin, glb.subarray(binAt + 8, binAt + 8 + glb.readUInt32LE(binAt)));
      await dropFiles(page, [gltf]);
      assert.match(await page.innerText('#errors'), /spider\.gltf could not be read as glTF[^]*needs them dropped with it/);
      await dropFiles(page, [gltf, bin]);
      assert.equal(await page.isHidden('#errors'), true, await page.innerText('#errors'));
      const c = await character(page);
      assert.equal(c.name, 'spider.gltf');
      assert.equal(c.matched, c.joints - 1);
      // The FBX fixture (node rotations off the skin's bind pose) on the clip.
      await dropFiles(page, [join(ctx.root, 'tests/fixtures/character-spider.fbx')]);
      assert.equal(await page.isHidden('#errors'), true, await page.innerText('#errors'));
      assert.equal((await character(page)).name, 'character-spider.fbx');
      await bonesOnJoints(page, await state(page, () => window.__herd.shown.length), c.joints - 1);
      assert.deepEqual(page.problems, []);
    },
  },
];

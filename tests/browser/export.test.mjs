/**
 * GLB export and the export options from the pages: a variation's GLB download from the single
 * view passes the Khronos glTF validator with no errors and, read back with three.js's GLTFLoader
 * (tests/browser/pages/gltfloader.js), puts every joint and End Site where the page draws it,
 * at the clip's rate and at 60 fps in place (root held on the ground, the body about it as shown);
 * the BVH follows the same options; the crowd's GLB zip holds one valid GLB per agent, placed.
 */
import assert from 'node:assert/strict';
import { unzipSync } from 'fflate';
import validator from 'gltf-validator';
import { generate } from './app.test.mjs';
import { generateCrowd, lonelyAgent, openCrowd } from './crowd.test.mjs';

/** The bytes of a download. */
async function bytesOf(download) {
  const chunks = [];
  for await (const c of await download.createReadStream()) chunks.push(c);
  return new Uint8Array(Buffer.concat(chunks));
}

/** Validator errors of a GLB as "CODE: message" lines. */
async function glbErrors(bytes) {
  const report = await validator.validateBytes(bytes, { maxIssues: 0 });
  return report.issues.messages.filter((m) => m.severity === 0).map((m) => `${m.code}: ${m.message}`);
}

/** Joint world positions (times.length * K * 3) of a GLB read back in the browser by GLTFLoader. */
async function readBack(ctx, bytes, times, up) {
  const page = await ctx.newPage();
  await page.goto(`${ctx.url}__test/bvhloader.html`); // its import map resolves three for the module
  await page.addScriptTag({ type: 'module', url: `${ctx.url}__test/gltfloader.js` });
  await page.waitForFunction(() => window.glbReady === true);
  return page.evaluate(([b, t, u]) => window.threeGlbPositions(b, t, u), [Buffer.from(bytes).toString('base64'), times, up]);
}

/** Bounding-box diagonal of frame 0 of (F, P, 3) positions: the skeleton's size for tolerances. */
function size0(pos, P) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let n = 0; n < P; n++) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], pos[n * 3 + k]); hi[k] = Math.max(hi[k], pos[n * 3 + k]); }
  return Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
}

export const tests = [
  {
    name: 'a variation\'s GLB download validates and reads back in three.js GLTFLoader to the FK shown, at the clip rate and at 60 fps in place; the BVH follows the options',
    async run(ctx) {
      const page = await ctx.openApp();
      await generate(page, { n: 1, seconds: 4, steps: 10, seed: 7 });
      const { model, positions, points, frameTime } = await page.evaluate(() => {
        const h = window.__herd, i = h.shown.findIndex((s) => s.kind === 'variation');
        return { model: h.model, positions: h.positions(i), points: h.points, frameTime: h.frameTime };
      });
      const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
      const upAxis = (await (await page.request.get(`${ctx.url}models/${index.default}/manifest.json`)).json()).features.up_axis;
      const P = points, F = positions.length / (P * 3), tol = 1e-4 * size0(positions, P);
      const glbButton = page.locator('#variation-list li.variation button.glb').first();

      const [d1] = await Promise.all([page.waitForEvent('download'), glbButton.click()]);
      assert.equal(d1.suggestedFilename(), `${model}_seed7_4.0s.glb`);
      const glb1 = await bytesOf(d1);
      assert.deepEqual(await glbErrors(glb1), []);
      const back1 = await readBack(ctx, glb1, Array.from({ length: F }, (_, f) => f * frameTime), upAxis);
      assert.equal(back1.joints, P, 'the skin holds every joint and End Site');
      assert.equal(back1.animations, 1);
      let worst = 0;
      for (let i = 0; i < positions.length; i++) worst = Math.max(worst, Math.abs(back1.positions[i] - positions[i]));
      assert.ok(worst < tol, `the GLB read back differs from the motion shown by ${worst} (tolerance ${tol})`);

      await page.selectOption('#export-fps', '60');
      await page.check('#export-in-place');
      const [d2] = await Promise.all([page.waitForEvent('download'), glbButton.click()]);
      assert.equal(d2.suggestedFilename(), `${model}_seed7_4.0s_60fps_inplace.glb`);
      const glb2 = await bytesOf(d2);
      assert.deepEqual(await glbErrors(glb2), []);
      const N = Math.round((F - 1) * frameTime * 60) + 1;
      const back2 = await readBack(ctx, glb2, Array.from({ length: N }, (_, k) => k / 60), upAxis);
      const ground = upAxis === 1 ? [0, 2] : [0, 1];
      let worstRel = 0, worstRoot = 0, compared = 0;
      for (let k = 0; k < N; k++) {
        const o = k * P * 3;
        for (const a of ground) worstRoot = Math.max(worstRoot, Math.abs(back2.positions[o + a] - positions[a]));
        const f = (k / 60) / frameTime;
        if (Math.abs(f - Math.round(f)) > 1e-6) continue; // the page has no frame at this time
        const p = Math.round(f) * P * 3;
        compared++;
        for (let n = 1; n < P; n++) {
          for (let c = 0; c < 3; c++) {
            const rel = back2.positions[o + n * 3 + c] - back2.positions[o + c], shown = positions[p + n * 3 + c] - positions[p + c];
            worstRel = Math.max(worstRel, Math.abs(rel - shown));
          }
        }
      }
      assert.ok(compared >= F / 2, `only ${compared} exported frames fall on frames of the page`);
      assert.ok(worstRoot < tol, `in place, the root moves ${worstRoot} on the ground`);
      assert.ok(worstRel < tol, `in place, the body about the root differs from the motion shown by ${worstRel}`);

      const [d3] = await Promise.all([page.waitForEvent('download'), page.locator('#variation-list li.variation button.download').first().click()]);
      assert.equal(d3.suggestedFilename(), `${model}_seed7_4.0s_60fps_inplace.bvh`);
      const bvh = new TextDecoder().decode(await bytesOf(d3));
      assert.match(bvh, /\nFrame Time: 0\.016666666666666666\n/);
      assert.match(bvh, new RegExp(`\\nFrames: ${N}\\n`));
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'the crowd\'s GLB zip: one valid GLB per agent at the export frame rate, named in placements.json, each placed; a clicked agent\'s GLB is its file',
    async run(ctx) {
      const page = await openCrowd(ctx);
      await generateCrowd(page, { count: 4, min: 2, max: 2, steps: 4, seed: 3, loop: false, closeness: 0 });
      await page.selectOption('#export-fps', '24');
      const [zip] = await Promise.all([page.waitForEvent('download'), page.click('#download-zip-glb')]);
      assert.match(zip.suggestedFilename(), /_crowd_seed3_4_glb\.zip$/);
      const files = unzipSync(await bytesOf(zip));
      const pl = JSON.parse(new TextDecoder().decode(files['placements.json']));
      assert.equal(pl.agents.length, 4);
      assert.deepEqual(Object.keys(files).sort(), [...pl.agents.map((a) => a.file), 'placements.json'].sort());
      assert.equal(pl.frame_time, 1 / 24);
      assert.deepEqual(pl.export, { format: 'glb', fps: 24, in_place: false, heading: 'keep' });
      const [ia, ib] = pl.ground_axes;
      for (const a of pl.agents) {
        assert.match(a.file, /_24fps\.glb$/);
        assert.deepEqual(await glbErrors(files[a.file]), [], a.file);
        const back = await readBack(ctx, files[a.file], [0], pl.up_axis);
        // Frame 0's root stands on the agent's placement (the root is skin joint 0).
        assert.ok(Math.abs(back.positions[ia] - a.position[ia]) < 1e-3 && Math.abs(back.positions[ib] - a.position[ib]) < 1e-3,
          `${a.file}: root at ${back.positions.slice(0, 3)}, placed at ${a.position}`);
      }

      // A clicked agent's own GLB: the same file as in the zip.
      await page.click('#play');
      const target = await lonelyAgent(page, 20);
      assert.ok(target, 'no agent stands apart on screen to click');
      await page.mouse.click(target.x, target.y);
      assert.equal(await page.evaluate(() => window.__crowd.selected), target.i, 'the click did not select the agent under it');
      const [one] = await Promise.all([page.waitForEvent('download'), page.click('#agent-download-glb')]);
      const entry = pl.agents.find((a) => a.index === target.i);
      assert.equal(one.suggestedFilename(), entry.file);
      assert.deepEqual(await bytesOf(one), files[entry.file], 'the agent\'s GLB differs from its file in the zip');
      assert.deepEqual(page.problems, []);
    },
  },
];

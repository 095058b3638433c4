/**
 * The single view as a new user meets it: transport and camera controls, hide / solo, download
 * all, errors that show where the user looks, and model folders picked whole.
 */
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { unzipSync } from 'fflate';
import { generate } from './app.test.mjs';

const state = (page, fn, arg) => page.evaluate(fn, arg);

/** shared/DIFFUSION.md "Takes": the seed take j of a request with seed S is drawn with (mulberry32's mix32). */
function takeSeed(seed, j) {
  if (j === 0) return seed >>> 0;
  let a = ((((seed ^ 0x85ebca6b) >>> 0) + Math.imul(j, 0x9e3779b9)) >>> 0);
  a = (a + 0x6d2b79f5) | 0;
  let t = Math.imul(a ^ (a >>> 15), 1 | a);
  t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
  return (t ^ (t >>> 14)) >>> 0;
}
const playback = (page) => state(page, () => window.__herd.playback());

/** Ids that occur more than once in the page. */
async function repeatedIds(page) {
  return page.evaluate(() => {
    const seen = new Map();
    for (const el of document.querySelectorAll('[id]')) seen.set(el.id, (seen.get(el.id) ?? 0) + 1);
    return [...seen].filter(([, n]) => n > 1).map(([id]) => id);
  });
}

/** The bundled default model's files, fetched from the served site. */
async function bundledFiles(page, base) {
  const index = await (await page.request.get(`${base}models/index.json`)).json();
  const folder = `${base}models/${index.default}/`;
  const manifest = await (await page.request.get(`${folder}manifest.json`)).json();
  const get = async (name) => (await page.request.get(`${folder}${name}`)).body();
  const student = manifest.model.student ? { [manifest.model.student.file]: await get(manifest.model.student.file) } : {};
  return { manifest, files: { 'model.onnx': await get(manifest.model.file), ...student, 'manifest.json': Buffer.from(JSON.stringify(manifest)),
    'clip.bvh': await get(manifest.clip.bvh), 'clip.f32': await get(manifest.clip.features) } };
}

export const tests = [
  {
    name: 'transport, camera, hide / solo and download all in the single view',
    async run(ctx) {
      const page = await ctx.openApp();
      assert.deepEqual(await repeatedIds(page), [], 'an id occurs twice in index.html');
      await generate(page, { n: 3, seconds: 4, steps: 5 });
      const shown = await state(page, () => window.__herd.shown);
      assert.equal(shown.length, 4, 'the clip and three variations');

      // Every motion is on screen after generating, side by side without overlapping.
      const P = await state(page, () => window.__herd.points);
      for (let i = 0; i < shown.length; i++) {
        const ndc = await state(page, ([k]) => window.__herd.screen(k, 0), [i]);
        for (let k = 0; k < P; k++) {
          assert.ok(Math.abs(ndc[3 * k]) <= 1 && Math.abs(ndc[3 * k + 1]) <= 1, `motion ${i} point ${k} is off screen: ${ndc.slice(3 * k, 3 * k + 2)}`);
        }
      }
      const xs = [];
      for (let i = 0; i < shown.length; i++) {
        const pts = await state(page, ([k]) => window.__herd.displayed(k, 0), [i]);
        const x = pts.filter((_, j) => j % 3 === 0);
        xs.push([Math.min(...x), Math.max(...x)]);
      }
      for (let i = 1; i < xs.length; i++) assert.ok(xs[i][0] > xs[i - 1][1], `motions ${i - 1} and ${i} overlap: ${xs[i - 1]} / ${xs[i]}`);

      // Toggling the training clip keeps the camera where it is.
      await page.click('#play'); // pause: with follow on, playing moves the camera
      const cam = await state(page, () => window.__herd.camera());
      await page.click('#show-clip');
      assert.equal((await state(page, () => window.__herd.shown)).length, 3);
      // Equal up to rounding: OrbitControls recomputes the pose from spherical coordinates each update.
      const after = await state(page, () => window.__herd.camera());
      assert.equal(after.length, cam.length);
      const scale = Math.max(...cam.map(Math.abs));
      after.forEach((v, i) => assert.ok(Math.abs(v - cam[i]) <= 1e-9 * scale, `toggling the training clip moved the camera: ${after} / ${cam}`));
      await page.click('#show-clip');

      // The transport's Loop box sets playback looping; the generation's Seamless loop does not.
      assert.equal((await playback(page)).loop, true);
      await page.click('#play-loop');
      assert.equal((await playback(page)).loop, false, 'the transport Loop box does not switch playback looping');
      await page.click('#seamless');
      assert.equal((await playback(page)).loop, false, 'Seamless loop switched playback looping');
      assert.equal(await page.isChecked('#seamless'), true);
      await page.click('#seamless');
      await page.click('#play-loop');

      // Scrubbing pauses; arrow keys step frames (Shift: ten); Home goes to frame 0.
      await page.click('#play');
      assert.equal((await playback(page)).playing, true);
      await page.locator('#scrub').fill('0.5');
      let pb = await playback(page);
      assert.equal(pb.playing, false, 'scrubbing does not pause');
      assert.ok(Math.abs(pb.frame - (pb.frames - 1) / 2) <= 1, `scrubbed to the middle, frame ${pb.frame} of ${pb.frames}`);
      await page.mouse.click(700, 300); // the stage: keys go to the page
      const f0 = (await playback(page)).frame;
      await page.keyboard.press('ArrowRight');
      assert.equal((await playback(page)).frame, f0 + 1);
      await page.keyboard.press('Shift+ArrowLeft');
      assert.equal((await playback(page)).frame, f0 - 9);
      await page.keyboard.press('Home');
      assert.equal((await playback(page)).frame, 0);
      await page.waitForTimeout(100);
      assert.match(await page.innerText('#time-text'), /^frame 0 \/ \d+ · 0\.00 \/ \d+\.\d\d s$/);
      await page.waitForFunction(() => /^\d+ fps$/.test(document.getElementById('fps-text').textContent), null, { timeout: 5000 });

      // Space after a BVH download plays or pauses; it does not download again.
      const downloads = [];
      page.on('download', (d) => downloads.push(d.suggestedFilename()));
      const playing = (await playback(page)).playing;
      await page.locator('#variation-list li.variation button.download').first().click();
      await page.waitForTimeout(300);
      await page.keyboard.press('Space');
      await page.waitForTimeout(500);
      assert.equal(downloads.length, 1, `downloads after BVH and Space: ${downloads}`);
      assert.equal((await playback(page)).playing, !playing, 'Space after the BVH button did not play or pause');

      // Camera presets: the top view looks down on the motions.
      await page.selectOption('#view', 'top');
      const [px, py, pz, tx, ty, tz] = await state(page, () => window.__herd.camera());
      assert.ok(py - ty > 0.99 * Math.hypot(px - tx, py - ty, pz - tz), 'the top view is not from above');
      await page.selectOption('#view', 'perspective');
      await page.click('#frame-all');

      // Solo one variation, solo it again to show all; hide the clip.
      await page.locator('#variation-list li.variation button.solo').nth(1).click();
      assert.deepEqual((await state(page, () => window.__herd.shown)).map((s) => s.visible), [false, false, true, false]);
      await page.locator('#variation-list li.variation button.solo').nth(1).click();
      assert.deepEqual((await state(page, () => window.__herd.shown)).map((s) => s.visible), [true, true, true, true]);
      await page.locator('#variation-list li.clip button.visibility').click();
      assert.deepEqual((await state(page, () => window.__herd.shown)).map((s) => s.visible), [false, true, true, true]);
      assert.match(await page.innerText('#variation-list li.clip button.visibility'), /Show/);

      // Download all: one zip with every variation's BVH.
      const [zip] = await Promise.all([page.waitForEvent('download'), page.click('#download-all')]);
      const file = join(ctx.tmp, zip.suggestedFilename());
      await zip.saveAs(file);
      const entries = unzipSync(new Uint8Array((await import('node:fs')).readFileSync(file)));
      assert.deepEqual(Object.keys(entries), shown.slice(1).map((s) => s.file));
      for (const data of Object.values(entries)) assert.match(new TextDecoder().decode(data.subarray(0, 9)), /^HIERARCHY/);
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'a refused Generate at 1024x700 shows its error on screen, once, and clears the old status',
    async run(ctx) {
      const page = await ctx.openApp();
      await page.setViewportSize({ width: 1024, height: 700 });
      await generate(page, { n: 1, seconds: 2, steps: 5 });
      assert.equal(await page.innerText('#progress-text'), 'done');
      await page.fill('#n-variations', '3');
      await page.fill('#length', '600');
      await page.click('#generate');
      await page.waitForFunction(() => !document.getElementById('errors').hidden, null, { timeout: 5000 });
      const box = await page.locator('#errors').boundingBox();
      assert.ok(box && box.y >= 0 && box.y + Math.min(box.height, 40) <= 700 && box.x >= 0 && box.x + box.width <= 1024,
        `the error panel is not in the window: ${JSON.stringify(box)}`);
      const text = await page.innerText('#errors');
      assert.equal(text.split('Check the generation settings').length - 1, 1, `the headline repeats: ${text}`);
      assert.match(text, /ask for at most \d+ variations/);
      assert.equal(await page.isVisible('#progress'), false, 'the previous run\'s "done" stays on screen');
      assert.match(await page.innerText('#gen-info'), /Not generated/);
      await page.click('#errors .close');
      assert.equal(await page.isVisible('#errors'), false, 'the error panel does not close');
    },
  },
  {
    name: 'a whole model folder opens (unused files ignored and named); a lone or foreign BVH is explained',
    async run(ctx) {
      const page = await ctx.openApp();
      const { manifest, files } = await bundledFiles(page, ctx.url);
      const paths = {};
      for (const [name, data] of Object.entries({ ...files, 'checkpoint.pt': Buffer.from('not read by the page'), 'notes.txt': Buffer.from('x') })) {
        paths[name] = join(ctx.tmp, name);
        writeFileSync(paths[name], data);
      }
      await page.setInputFiles('#file-input', Object.values(paths));
      await page.waitForFunction(() => window.__herd.status === 'ready' && window.__herd.files, null, { timeout: 30_000 });
      assert.equal(await page.isVisible('#errors'), false, await page.innerText('#errors'));
      assert.deepEqual(await state(page, () => window.__herd.files), {
        used: ['model.onnx', ...(manifest.model.student ? [manifest.model.student.file] : []), 'manifest.json', 'clip.bvh', 'clip.f32'],
        ignored: ['checkpoint.pt', 'notes.txt'] });
      assert.match(await page.innerText('#model-info'), /ignored checkpoint\.pt, notes\.txt/);

      const errorAfter = async (names) => {
        await page.setInputFiles('#file-input', names.map((n) => paths[n]));
        await page.waitForFunction(() => !document.getElementById('errors').hidden && window.__herd.status === 'ready', null, { timeout: 30_000 });
        return page.innerText('#errors');
      };
      // A BVH alone: a clip to train, with the command.
      paths['walk.bvh'] = join(ctx.tmp, 'walk.bvh');
      writeFileSync(paths['walk.bvh'], 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
        '  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 0 0 0 0 0\n0 0 0 0 0 0\n');
      let text = await errorAfter(['walk.bvh']);
      assert.match(text, /walk\.bvh is a clip, not a model: train it first/);
      assert.match(text, /npm run train -- CLIP\.bvh --out web\/public\/models\/NAME/);
      // A model with another skeleton's BVH: the message names the dropped file.
      text = await errorAfter(['model.onnx', ...(manifest.model.student ? [manifest.model.student.file] : []), 'manifest.json', 'walk.bvh']);
      assert.match(text, /walk\.bvh is not the manifest's skeleton/);
      assert.doesNotMatch(text, /clip\.bvh/);
      assert.equal(await state(page, () => window.__herd.model), manifest.name, 'the model stays loaded');
    },
  },
  {
    name: 'Variety: 0 starts from the clip (its frames come back), 100 from noise; the steps below the start step run; the sampler and steps start at the calibrated ones',
    async run(ctx) {
      const page = await ctx.openApp();
      const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
      const manifest = await (await page.request.get(`${ctx.url}models/${index.default}/manifest.json`)).json();
      assert.equal(await page.inputValue('#mode'), manifest.sampling.sampler ?? 'ddim', 'the calibrated sampler is the default');
      assert.equal(Number(await page.inputValue('#steps')), manifest.sampling.steps, 'the calibrated steps are the default');
      if (manifest.model.student) { // the distilled student: offered, run on its own network at its own steps
        assert.equal(await page.isDisabled('#steps'), manifest.sampling.sampler === 'distilled', 'the student runs only its own steps');
        const own = await generate(page, { n: 1, seconds: 3, seed: 4, mode: 'distilled' });
        const K = manifest.model.student.steps, grid = Array.from({ length: K }, (_, k) => Math.floor(k * 999 / (K - 1) + 0.5));
        assert.equal(own.params.mode, 'distilled');
        assert.equal(own.netCalls, 1 + grid.filter((t) => t < own.params.startStep).length, 'DDIM\'s visits from the start step');
        assert.match(await page.innerText('#model-info'), new RegExp(`a distilled ${K}-step student`));
      }
      if (manifest.sampling.solver) { // a distilled folder's own sampler starts at its calibrated count, not 50
        await page.selectOption('#mode', manifest.sampling.solver.sampler);
        assert.equal(Number(await page.inputValue('#steps')), manifest.sampling.solver.steps, 'the solver at its calibrated count');
        assert.equal(await page.isDisabled('#steps'), false);
      }
      await page.selectOption('#mode', 'ddim');
      assert.equal(await page.inputValue('#steps'), (manifest.sampling.sampler ?? 'ddim') !== 'ddim' ? '50' : String(manifest.sampling.steps),
        'DDIM, when it is not the model\'s sampler, starts at the reference\'s 50 steps');
      assert.equal(await page.isDisabled('#variety'), false, 'the bundled model has clip.f32: Variety is available');
      await page.locator('#lock-feet').uncheck(); // the motions as sampled: this test measures the sampler
      // Each frame's pose as its joints' distances to the root (blind to where the body stands and
      // faces); the mean distance, frame by frame, of a variation to the best-aligned window of the clip.
      const nearestToClip = async () => page.evaluate(() => {
        const h = window.__herd, P = h.points;
        const shape = (pos) => {
          const out = [];
          for (let f = 0; f < pos.length / (P * 3); f++) {
            const row = [];
            for (let k = 1; k < P; k++) {
              row.push(Math.hypot(...[0, 1, 2].map((a) => pos[(f * P + k) * 3 + a] - pos[f * P * 3 + a])));
            }
            out.push(row);
          }
          return out;
        };
        const clip = shape(h.positions(0)), v = shape(h.positions(1)), G = clip.length;
        let best = Infinity; // the best-aligned window of the clip (wrapping), as a sequence
        for (let o = 0; o < G; o++) {
          let sum = 0;
          v.forEach((row, f) => { const c = clip[(o + f) % G]; sum += Math.sqrt(row.reduce((d, x, k) => d + (x - c[k]) ** 2, 0) / row.length); });
          best = Math.min(best, sum / v.length);
        }
        return best;
      });
      await page.locator('#variety').fill('0');
      assert.match(await page.innerText('#variety-text'), /from the clip noised to step 10 of 1000/);
      assert.doesNotMatch(await page.innerText('#variety-text'), /measured after training/, 'variety 0 was not a calibration candidate');
      const near = await generate(page, { n: 1, seconds: 3, steps: 50, seed: 4 });
      assert.equal(near.netCalls, 2, 'variety 0 starts at step 10: the respaced steps below it are just 0');
      assert.equal(near.params.startStep, 10);
      const dNear = await nearestToClip();
      await page.locator('#variety').fill('100');
      assert.match(await page.innerText('#variety-text'), /fully new/);
      assert.match(await page.innerText('#variety-text'), /measured after training: its samples show \d+% of the clip's 1-s windows, their locked feet slide \d+\.\d\dx/);
      const far = await generate(page, { n: 1, seconds: 3, steps: 50, seed: 4 });
      assert.equal(far.netCalls, 50);
      assert.equal(far.params.startStep, undefined);
      const dFar = await nearestToClip();
      assert.ok(dNear < 0.5 * dFar, `at variety 0 the poses are not nearer the clip's: ${dNear} vs ${dFar} at 100`);
      await page.locator('#variety').fill('50');
      const mid = await generate(page, { n: 1, seconds: 3, steps: 50, seed: 4 });
      const respaced = Array.from({ length: 50 }, (_, k) => Math.floor(k * 999 / 49 + 0.5));
      assert.equal(mid.netCalls, 1 + respaced.filter((t) => t < 505).length, 'variety 0.5 starts at step 505');
      const solver = await generate(page, { n: 1, seconds: 3, steps: 8, seed: 4, mode: 'dpmpp2m' });
      assert.equal(solver.netCalls, 8, 'DPM-Solver++(2M) makes its 8 calls from step 505 down');
      assert.equal(solver.params.mode, 'dpmpp2m');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'Takes: the field starts at the model\'s calibrated takes; K takes make K times the calls, each variation one of its takes, the info line says how much of the clip they show',
    async run(ctx) {
      const page = await ctx.openApp();
      const { manifest } = await bundledFiles(page, ctx.url);
      assert.equal(Number(await page.inputValue('#takes')), manifest.sampling.takes ?? 1, 'Takes starts at manifest sampling.takes');
      await page.locator('#lock-feet').uncheck(); // the variations as generated, to compare with the takes
      const variations = () => page.evaluate(() => [1, 2].map((i) => window.__herd.positions(i)));
      const opts = { n: 2, seconds: 3, steps: 8, mode: 'ddim' };
      const each = [];
      for (let j = 0; j < 3; j++) {
        const one = await generate(page, { ...opts, seed: takeSeed(7, j), takes: 1 });
        assert.equal(one.takes, 1);
        assert.equal(one.coverage, null);
        each.push({ calls: one.netCalls, shown: await variations() });
      }
      const best = await generate(page, { ...opts, seed: 7, takes: 3 });
      assert.equal(best.takes, 3);
      assert.equal(best.netCalls, 3 * each[0].calls, 'three takes make three times the network calls');
      assert.ok(best.coverage && best.coverage.kept >= best.coverage.all, `the kept takes cover at least the mean take: ${JSON.stringify(best.coverage)}`);
      assert.match(await page.innerText('#gen-info'), /Best of 3 takes: the kept takes show \d+% of the clip's 1-s windows \(all takes \d+%\)\./);
      const shown = await variations();
      for (let b = 0; b < 2; b++) {
        const diff = each.map((e) => Math.max(...e.shown[b].map((v, i) => Math.abs(v - shown[b][i]))));
        assert.ok(Math.min(...diff) < 1e-4, `variation ${b + 1} is none of its three takes (differences ${diff})`);
      }
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'Lock feet: on by default, the info line says what it holds, the toggle redraws and the BVH download follows it',
    async run(ctx) {
      const page = await ctx.openApp();
      assert.equal(await page.isChecked('#lock-feet'), true, 'Lock feet is on by default');
      await generate(page, { n: 1, seconds: 3, steps: 8, seed: 2 });
      assert.match(await page.innerText('#gen-info'), /Lock feet: 8 feet, planted on \d+% of their frames \(1 of 1 motion\)\./);
      const shown = () => page.evaluate(() => window.__herd.positions(1));
      const bvh = async (name) => {
        const [file] = await Promise.all([page.waitForEvent('download'), page.locator('#variation-list li.variation button.download').first().click()]);
        const path = join(ctx.tmp, name);
        await file.saveAs(path);
        return (await import('node:fs')).readFileSync(path, 'utf8');
      };
      const locked = await shown(), lockedBvh = await bvh('locked.bvh');
      await page.locator('#lock-feet').uncheck();
      const raw = await shown(), rawBvh = await bvh('raw.bvh');
      assert.equal(raw.length, locked.length);
      const moved = Math.max(...raw.map((v, i) => Math.abs(v - locked[i])));
      assert.ok(moved > 1e-3, `unchecking Lock feet redraws the motion as generated (largest change ${moved})`);
      assert.notEqual(rawBvh, lockedBvh, 'the BVH download follows the toggle');
      await page.locator('#lock-feet').check();
      assert.deepEqual(await shown(), locked, 'checking it again shows the same locked motion (computed once)');
      assert.deepEqual(page.problems, []);
    },
  },
];

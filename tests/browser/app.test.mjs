/**
 * The app end to end in headless Chromium, on the production build and the bundled default
 * model: generation, animation, BVH download read back by three.js and by the trainer,
 * seeding, cancel, broken model files reported in the page, and a Z-up clip shown upright.
 */
import assert from 'node:assert/strict';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';

/** Fill the generation form, press Generate, wait for the result; returns window.__herd.lastTimings. */
export async function generate(page, { n = 3, seconds = 10, steps = 50, mode = 'ddim', seed = 1, takes = 1 } = {}) {
  await page.fill('#n-variations', String(n));
  if (await page.isEnabled('#takes')) await page.fill('#takes', String(takes)); // 1: the network calls the tests count are one take's
  await page.fill('#length', String(seconds));
  await page.selectOption('#mode', mode);
  if (mode !== 'ancestral' && mode !== 'distilled') await page.fill('#steps', String(steps)); // a student runs its own steps
  await page.fill('#seed', String(seed));
  await page.evaluate(() => { window.__before = window.__herd.lastTimings; });
  await page.click('#generate');
  await page.waitForFunction(() => (window.__herd.status === 'ready' && window.__herd.lastTimings !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 120_000 });
  const errors = await page.evaluate(() => (document.getElementById('errors').hidden ? '' : document.getElementById('errors').innerText));
  assert.equal(errors, '', 'the page shows an error after Generate');
  const t = await page.evaluate(() => window.__herd.lastTimings);
  if (process.env.HERD_DEBUG) console.log('generate', JSON.stringify(t));
  return t;
}

async function canvasShot(page) {
  return page.locator('#viewport canvas').screenshot();
}

/** The default model's folder URL, from the served models/index.json. */
async function defaultModelUrl(page, base) {
  const index = await (await page.request.get(`${base}models/index.json`)).json();
  return `${base}models/${index.default}/`;
}

export const tests = [
  {
    name: 'opens the default model, generates 3 variations, the canvas animates, Cancel stops within a step',
    async run(ctx) {
      const page = await ctx.openApp();
      const info = await page.evaluate(() => window.__herd.info);
      assert.equal(info.backend, 'wasm');
      assert.ok(info.crossOriginIsolated, 'the build is served cross-origin isolated, so ORT may use threads');
      // The Variety slider starts at the model's calibrated default (manifest sampling.variety).
      const manifest = await (await page.request.get(`${await defaultModelUrl(page, ctx.url)}manifest.json`)).json();
      const variety = manifest.sampling.variety;
      assert.ok(variety > 0 && variety < 1, `the bundled model is calibrated: sampling.variety ${variety}`);
      assert.equal(Number(await page.inputValue('#variety')), Math.round(variety * 100));
      assert.match(await page.innerText('#variety-text'), /this model's calibrated default/);
      const measured = manifest.training.variety_calibration;  // the calibration's numbers at the default, under the slider
      const at = (rows) => rows.find((r) => Math.round(r[0] * 100) === Math.round(variety * 100))[1];
      assert.ok((await page.innerText('#variety-text')).includes(
        `its samples show ${Math.round(100 * at(measured.variety_coverage))}% of the clip's 1-s windows, ` +
        `their locked feet slide ${at(measured.variety_skate).toFixed(2)}x as fast as the clip's`));
      const t = await generate(page, { n: 3, seconds: 10, steps: 50 });
      assert.equal(t.params.batch, 3);
      const t0 = Math.floor(10 + 989 * variety + 0.5);
      const respaced = Array.from({ length: 50 }, (_, k) => Math.floor(k * 999 / 49 + 0.5));
      assert.equal(t.netCalls, 1 + respaced.filter((s) => s < t0).length,
        'one network call per respaced step below the variety\'s start step, the whole batch at once');
      const shown = await page.evaluate(() => window.__herd.shown);
      assert.equal(shown.filter((s) => s.kind === 'variation').length, 3);
      assert.equal(shown[0].kind, 'clip', 'the training clip is shown beside the variations');
      const frameTime = await page.evaluate(() => window.__herd.frameTime);
      for (const s of shown.slice(1)) assert.equal(s.frames, Math.round(10 / frameTime));
      assert.equal(await page.locator('#variation-list li.variation button.download').count(), 3);
      const a = await canvasShot(page);
      await page.waitForTimeout(400);
      const b = await canvasShot(page);
      assert.ok(!a.equals(b), 'two screenshots 0.4 s apart are identical: the motion does not play');
      // Paused, the picture holds still.
      await page.click('#play');
      await page.waitForTimeout(200);
      const c = await canvasShot(page);
      await page.waitForTimeout(300);
      const d = await canvasShot(page);
      assert.ok(c.equals(d), 'the canvas still changes while paused');

      // Cancel stops a full ancestral run within a step, and the app stays usable.
      await page.fill('#n-variations', '1');
      await page.fill('#length', '4');
      await page.selectOption('#mode', 'ancestral');
      await page.locator('#variety').fill('100'); // all T steps from noise (the default variety starts lower)
      await page.click('#generate');
      await page.waitForFunction(() => window.__herd.progress.done >= 5, null, { timeout: 60_000 });
      assert.match(await page.innerText('#progress-text'), /^step \d+\/1000, .* left$/);
      // The page answers while the worker samples: Play/Pause toggles mid-run.
      const label = await page.innerText('#play');
      await page.click('#play');
      assert.notEqual(await page.innerText('#play'), label, 'Play/Pause did not respond during generation');
      assert.equal(await page.evaluate(() => window.__herd.status), 'generating');
      await page.click('#cancel');
      await page.waitForFunction(() => window.__herd.status === 'ready', null, { timeout: 10_000 });
      const cancel = await page.evaluate(() => window.__herd.lastCancel);
      assert.ok(cancel && cancel.total === 1000 && cancel.stoppedAt < 1000, `not cancelled: ${JSON.stringify(cancel)}`);
      assert.ok(cancel.stoppedAt - cancel.requestedAt <= 1, `the worker ran ${cancel.stoppedAt - cancel.requestedAt} steps after it read Cancel`);
      assert.equal(await page.innerText('#progress-text'), 'cancelled');
      assert.equal(await page.evaluate(() => window.__herd.lastTimings.params.mode), 'ddim', 'a cancelled run left a result');
      assert.equal(await page.evaluate(() => window.__herd.shown.filter((s) => s.kind === 'variation').length), 3, 'Cancel dropped the shown variations');
      const after = await generate(page, { n: 1, seconds: 2, steps: 5 });
      assert.equal(after.netCalls, 5, 'the next generation after Cancel runs normally');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'a downloaded BVH reads back in three.js BVHLoader and the trainer with the FK shown; seeds repeat',
    async run(ctx) {
      const page = await ctx.openApp();
      await generate(page, { n: 2, seconds: 6, steps: 30, seed: 7 });
      const model = await page.evaluate(() => window.__herd.model);
      const [download] = await Promise.all([
        page.waitForEvent('download'),
        page.locator('#variation-list li.variation button.download').first().click(),
      ]);
      assert.equal(download.suggestedFilename(), `${model}_seed7_6.0s.bvh`);
      const file = join(ctx.tmp, download.suggestedFilename());
      await download.saveAs(file);
      const text = readFileSync(file, 'utf8');
      const { shownPositions, points } = await page.evaluate(() => {
        const h = window.__herd;
        return { shownPositions: h.positions(h.shown.findIndex((s) => s.kind === 'variation')), points: h.points };
      });
      const folder = await defaultModelUrl(page, ctx.url);
      const m = await (await page.request.get(`${folder}manifest.json`)).json();
      const J = m.skeleton.names.length;

      // three.js's own BVHLoader, joints matched by order with ENDSITE bones skipped.
      const loader = await ctx.newPage();
      await loader.goto(`${ctx.url}__test/bvhloader.html`);
      await loader.waitForFunction(() => window.threeReady === true);
      const axes = m.skeleton.channels.map((ch) => ch.filter((c) => c.endsWith('position')).map((c) => 'XYZ'.indexOf(c[0])));
      const three = await loader.evaluate(([t, ax]) => window.threeBvhPositions(t, ax), [text, axes]);
      assert.equal(three.bones, J);
      assert.deepEqual(three.names, m.skeleton.names);
      const F = three.frames;
      assert.equal(F * points * 3, shownPositions.length, 'as many frames as the motion shown');
      let maxThree = 0;
      for (let f = 0; f < F; f++) {
        for (let j = 0; j < J; j++) {
          for (let k = 0; k < 3; k++) {
            maxThree = Math.max(maxThree, Math.abs(three.positions[(f * J + j) * 3 + k] - shownPositions[(f * points + j) * 3 + k]));
          }
        }
      }

      // The trainer's parser and FK, against the training clip and the positions shown.
      const clipFile = join(ctx.tmp, 'clip.bvh');
      const clip = await page.request.get(`${folder}${m.clip?.bvh ?? 'clip.bvh'}`);
      assert.ok(clip.ok(), 'the default model folder has its training clip (manifest.clip.bvh)');
      writeFileSync(clipFile, await clip.text());
      const shownFile = join(ctx.tmp, 'shown.json');
      writeFileSync(shownFile, JSON.stringify({ positions: shownPositions, points }));
      const py = JSON.parse(ctx.python([join(ctx.root, 'tests', 'browser', 'bvh_check.py'), file, clipFile, shownFile]));
      const tol = 1e-4 * py.rest_size; // 6 decimals in the file
      assert.ok(maxThree < tol, `three.js FK differs from the motion shown by ${maxThree} (tolerance ${tol})`);
      assert.ok(py.same_names && py.same_parents && py.same_channels && py.same_end_sites, `not the training skeleton: ${JSON.stringify(py)}`);
      assert.ok(py.max_offset_diff < 1e-6, `offsets differ from the training clip's by ${py.max_offset_diff}`);
      // The clip file holds 8 significant digits of the frame time; the download the manifest's exact value.
      assert.ok(Math.abs(py.frame_time - py.clip_frame_time) <= 1e-7 * py.clip_frame_time, `frame time ${py.frame_time} vs the clip's ${py.clip_frame_time}`);
      assert.equal(py.frames, Math.round(6 / m.frame_time));
      assert.ok(py.max_fk_diff < tol, `the trainer's FK differs from the motion shown by ${py.max_fk_diff} (tolerance ${tol})`);
      assert.ok(py.min_window_diff_deg > 1, `the download matches a window of the training clip within ${py.min_window_diff_deg} degrees`);

      // The seed gives the same variation again, however many are generated with it.
      const firstVariation = () => page.evaluate(() => window.__herd.positions(window.__herd.shown.findIndex((s) => s.kind === 'variation')));
      const secondOfBatch = await page.evaluate(() => window.__herd.positions(window.__herd.shown.length - 1));
      assert.notDeepEqual(secondOfBatch, shownPositions, 'two variations of one batch are identical');
      await generate(page, { n: 1, seconds: 6, steps: 30, seed: 7 });
      assert.deepEqual(await firstVariation(), shownPositions, 'variation 0 of seed 7 changed when generated alone');
      await generate(page, { n: 1, seconds: 6, steps: 30, seed: 8 });
      assert.notDeepEqual(await firstVariation(), shownPositions, 'another seed gave the same motion');
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'broken model files dropped on the page are explained in the page',
    async run(ctx) {
      const page = await ctx.openApp();
      const folder = await defaultModelUrl(page, ctx.url);
      const good = await (await page.request.get(`${folder}manifest.json`)).json();
      if (good.model.student) { // these cases drop one .onnx: the model without its distilled student
        delete good.model.student;
        good.sampling = { ...good.sampling, sampler: 'ddim', steps: 50 };
        delete good.sampling.solver; // a distilled folder's own sampler, meaningless without the student
      }
      const onnx = await (await page.request.get(`${folder}${good.model.file}`)).body();
      const onnxFile = join(ctx.tmp, 'model.onnx');
      writeFileSync(onnxFile, onnx);
      const errorText = async () => {
        await page.waitForFunction(() => !document.getElementById('errors').hidden && window.__herd.status === 'ready', null, { timeout: 30_000 });
        return page.innerText('#errors');
      };
      const pick = async (manifest, name = 'manifest.json') => {
        const f = join(ctx.tmp, name);
        writeFileSync(f, typeof manifest === 'string' ? manifest : JSON.stringify(manifest));
        await page.setInputFiles('#file-input', [onnxFile, f]);
        return errorText();
      };

      // 1. Not JSON at all.
      let text = await pick('{"format": "herd-manifest",', 'broken.json');
      assert.match(text, /broken\.json is not valid JSON/);

      // 2. Valid JSON, breaks the schema: the field is named.
      const noSkeleton = structuredClone(good);
      delete noSkeleton.skeleton;
      text = await pick(noSkeleton);
      assert.match(text, /skeleton/);

      // 3. A consistent manifest for fewer channels than the model has: both numbers are named.
      const C = good.features.num_channels;
      const fewer = structuredClone(good);
      const last = fewer.features.slices.pop();
      const C2 = C - last.size;
      fewer.features.num_channels = C2;
      fewer.normalization.mean = fewer.normalization.mean.slice(0, C2);
      fewer.normalization.std = fewer.normalization.std.slice(0, C2);
      fewer.model.inputs[0].shape[1] = C2;
      fewer.model.outputs[0].shape[1] = C2;
      delete fewer.clip;
      text = await pick(fewer);
      assert.ok(text.includes(`the manifest says ${C2} feature channels, the model's input ${good.model.inputs[0].name} has ${C}`), text);

      // 4. Dropped (drag and drop) with no model file: says what is missing.
      await page.evaluate((json) => {
        const dt = new DataTransfer();
        dt.items.add(new File([json], 'manifest.json', { type: 'application/json' }));
        window.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
      }, JSON.stringify(good));
      text = await errorText();
      assert.match(text, /expected one \.onnx model file, got 0/);

      // The bundled model is still loaded and generates.
      assert.equal(await page.evaluate(() => window.__herd.model), good.name);
      const t = await generate(page, { n: 1, seconds: 2, steps: 5 });
      assert.equal(t.netCalls, 5);

      // 5. The right pair, dropped: opens (no error).
      const okFile = join(ctx.tmp, 'manifest.json');
      writeFileSync(okFile, JSON.stringify(good));
      await page.setInputFiles('#file-input', [onnxFile, okFile]);
      await page.waitForFunction(() => window.__herd.status === 'ready' && document.getElementById('errors').hidden, null, { timeout: 30_000 });
      assert.match(await page.innerText('#model-info'), new RegExp(`^${good.name}:`));
    },
  },
];

tests.push({
  name: 'a Z-up clip (zombie.bvh) is displayed standing upright on the ground',
  async run(ctx) {
    const zombie = join(ctx.root, '..', 'shared', 'bvh', 'AnimatedDrawings', 'zombie.bvh');
    if (!existsSync(zombie)) ctx.skip(`${zombie} is absent (the corpus lives in ../shared/bvh beside the repository)`);
    const dir = join(ctx.tmp, 'zombie');
    ctx.python(['-m', 'trainer', 'train', zombie, '--out', dir, '--max-steps', '20', '--width', '16', '--depth', '2',
      '--kernel', '3', '--time-dim', '16', '--batch', '4', '--quiet']);
    const manifest = JSON.parse(readFileSync(join(dir, 'manifest.json'), 'utf8'));
    assert.equal(manifest.features.up_axis, 2, 'the trainer detects zombie.bvh as Z-up');
    const page = await ctx.openApp();
    await page.setInputFiles('#file-input', ['model.onnx', 'manifest.json', 'clip.bvh', 'clip.f32'].map((f) => join(dir, f)));
    await page.waitForFunction((name) => window.__herd.status === 'ready' && window.__herd.model === name, manifest.name, { timeout: 60_000 });
    assert.equal(await page.evaluate(() => document.getElementById('errors').hidden), true, await page.innerText('#errors'));
    assert.equal(await page.evaluate(() => window.__herd.shown[0]?.kind), 'clip');
    const range = (xyz, axis) => {
      const v = xyz.filter((_, i) => i % 3 === axis);
      return [Math.min(...v), Math.max(...v)];
    };
    const extent = (xyz, axis) => { const [lo, hi] = range(xyz, axis); return hi - lo; };
    const file = await page.evaluate(() => window.__herd.positions(0));
    const P = await page.evaluate(() => window.__herd.points);
    const first = file.slice(0, P * 3);
    const shown = await page.evaluate(() => window.__herd.displayed(0, 0));
    // The file's up axis (Z) is three.js's Y on screen, its Y goes to -Z; sizes are kept.
    const [fx, fy, fz] = [0, 1, 2].map((a) => extent(first, a));
    const [sx, sy, sz] = [0, 1, 2].map((a) => extent(shown, a));
    assert.ok(Math.abs(fz - fy) > 0.2 * fz, `frame 0 must tell the axes apart: extents ${fx}, ${fy}, ${fz}`);
    for (const [a, b, what] of [[sx, fx, 'X'], [sy, fz, 'Y (the file\'s Z)'], [sz, fy, 'Z (the file\'s Y)']]) {
      assert.ok(Math.abs(a - b) < 1e-6 * fz, `on screen the body's extent along ${what} is ${a}, in the file ${b}`);
    }
    const height = sy;
    const feet = range(shown, 1)[0];
    const ground = manifest.features.ground_height;
    assert.ok(Math.abs(feet - ground) < 0.1 * height, `the lowest point (${feet.toFixed(2)}) is not on the ground (${ground.toFixed(2)})`);
  },
});

/**
 * The crowd's bodies (web/src/view/crowdBodies.ts) end to end: the bundled model's default crowd
 * is drawn as copies of its character (models/spider/character.glb), the "Bodies" box switches
 * to sticks and back, and the stage's pixels say so (the picture changes, comes back, and a body
 * covers each agent's root); model files dropped with a character draw it, so does a character
 * dropped alone (the model stays), and a file that is not a character is refused, naming it
 * (with model files: they open, drawn as sticks; alone: the bodies stay).
 */
import assert from 'node:assert/strict';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { inflateSync } from 'node:zlib';
import { ROOT } from './server.mjs';
import { generateCrowd, openCrowd } from './crowd.test.mjs';

/** RGB(A) pixels of an 8-bit, non-interlaced PNG (what the browser's screenshots are). */
function pngPixels(png) {
  let o = 8, w = 0, h = 0, channels = 0;
  const idat = [];
  while (o < png.length) {
    const len = png.readUInt32BE(o), type = png.toString('latin1', o + 4, o + 8), data = png.subarray(o + 8, o + 8 + len);
    if (type === 'IHDR') {
      w = data.readUInt32BE(0); h = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error('only 8-bit non-interlaced PNGs are read here');
      channels = { 2: 3, 6: 4 }[data[9]];
      if (!channels) throw new Error(`PNG colour type ${data[9]} is not RGB or RGBA`);
    }
    if (type === 'IDAT') idat.push(data);
    o += 12 + len;
  }
  const raw = inflateSync(Buffer.concat(idat)), stride = w * channels, out = new Uint8Array(h * stride);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= channels ? out[y * stride + x - channels] : 0, b = y ? out[(y - 1) * stride + x] : 0;
      const c = x >= channels && y ? out[(y - 1) * stride + x - channels] : 0;
      const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
      const pred = [0, a, b, (a + b) >> 1, pa <= pb && pa <= pc ? a : pb <= pc ? b : c][f];
      out[y * stride + x] = (line[x] + pred) & 255;
    }
  }
  return { w, h, channels, data: out };
}

/** How many pixels differ between two pictures of one size. */
function differing(p, q) {
  let n = 0;
  for (let k = 0; k < p.data.length; k += p.channels) {
    if (p.data[k] !== q.data[k] || p.data[k + 1] !== q.data[k + 1] || p.data[k + 2] !== q.data[k + 2]) n++;
  }
  return n;
}

/** RGB of pixel (x, y). */
const pixel = (p, x, y) => Array.from(p.data.subarray((y * p.w + x) * p.channels, (y * p.w + x) * p.channels + 3));

export const tests = [
  {
    name: 'crowd bodies: the bundled model\'s crowd is drawn as its character by default, the Bodies box switches to sticks and back',
    async run(ctx) {
      const page = await openCrowd(ctx);
      assert.equal(await page.evaluate(() => window.__crowd.character), 'models/spider/character.glb');
      assert.equal(await page.isChecked('#bodies'), true, 'Bodies is not on by default for a model with a character');
      assert.equal(await page.isDisabled('#bodies'), false);
      assert.equal(await page.innerText('#character-info'), 'Bodies: models/spider/character.glb.');
      await generateCrowd(page, { count: 6, min: 2, max: 3, steps: 2, seed: 5 });
      assert.equal(await page.evaluate(() => window.__crowd.bodiesShown()), 6);
      const canvas = page.locator('#viewport canvas');
      const a = await canvas.screenshot();
      await page.waitForTimeout(400);
      assert.ok(!a.equals(await canvas.screenshot()), 'two screenshots 0.4 s apart are identical: the bodies do not animate');
      await page.click('#play'); // pause: the three pictures below show the same time
      await page.waitForTimeout(300);
      const bodies = pngPixels(await canvas.screenshot());
      await page.setChecked('#bodies', false);
      await page.waitForTimeout(300);
      assert.equal(await page.evaluate(() => window.__crowd.bodiesShown()), 0);
      const sticks = pngPixels(await canvas.screenshot());
      await page.setChecked('#bodies', true);
      await page.waitForTimeout(300);
      assert.equal(await page.evaluate(() => window.__crowd.bodiesShown()), 6);
      const again = pngPixels(await canvas.screenshot());
      const changed = differing(bodies, sticks);
      if (process.env.HERD_DEBUG) console.log('pixels that differ: bodies / sticks', changed, 'bodies / bodies again', differing(bodies, again));
      assert.ok(changed > 1000, `only ${changed} pixels differ between bodies and sticks`);
      assert.equal(differing(bodies, again), 0, 'switching back to bodies does not draw the same picture');
      // At each agent's root a body is drawn: the pixel there is not the stage's background.
      const roots = await page.evaluate(() => Array.from({ length: 6 }, (_, i) => window.__crowd.screenOf(i)));
      const box = await canvas.boundingBox();
      for (const [x, y] of roots) {
        const px = pixel(bodies, Math.round(x - box.x), Math.round(y - box.y));
        assert.ok(Math.abs(px[0] - 0x20) + Math.abs(px[1] - 0x24) + Math.abs(px[2] - 0x2c) > 30, `no body at an agent's root (${x}, ${y}): ${px}`);
      }
      assert.deepEqual(page.problems, []);
    },
  },
  {
    name: 'crowd bodies: model files dropped with a character draw it, so does a character dropped alone; a file that is not a character is refused, naming it',
    async run(ctx) {
      const page = await openCrowd(ctx);
      const index = await (await page.request.get(`${ctx.url}models/index.json`)).json();
      const folder = `${ctx.url}models/${index.default}/`;
      const manifest = await (await page.request.get(`${folder}manifest.json`)).json();
      const dir = join(ctx.tmp, 'crowd-bodies-drop');
      mkdirSync(dir, { recursive: true });
      const files = { 'manifest.json': JSON.stringify({ ...manifest, name: 'dropped-spider' }) };
      const networks = [manifest.model.file, ...(manifest.model.student ? [manifest.model.student.file] : [])]; // the model and its distilled student
      for (const f of [...networks, manifest.clip.bvh, manifest.clip.features]) files[f] = await (await page.request.get(`${folder}${f}`)).body();
      files['my spider.glb'] = readFileSync(join(ROOT, 'web/public/models/spider/character.glb'));
      files['box.glb'] = readFileSync(join(ROOT, 'tests/fixtures/character-static.glb'));
      for (const [name, data] of Object.entries(files)) writeFileSync(join(dir, name), data);
      const model = Object.keys(files).filter((f) => !f.endsWith('.glb')).map((f) => join(dir, f));

      const bodiesShown = () => page.evaluate(() => window.__crowd.bodiesShown());
      const character = () => page.evaluate(() => window.__crowd.character);
      const noErrors = async () => assert.equal(await page.evaluate(() => document.getElementById('errors').hidden), true, await page.innerText('#errors'));

      // Model files with a file that is not a character: the model opens, drawn as sticks, and the page says why.
      await page.setInputFiles('#file-input', [...model, join(dir, 'box.glb')]);
      await page.waitForFunction(() => window.__crowd.status === 'ready' && window.__crowd.model === 'dropped-spider', null, { timeout: 60_000 });
      let text = await page.innerText('#errors');
      assert.match(text, /Could not use the model's character, so the agents are sticks/);
      assert.match(text, /box\.glb is not a character/);
      assert.equal(await character(), null);
      assert.equal(await page.isChecked('#bodies'), false);
      assert.equal(await page.isDisabled('#bodies'), true);
      assert.equal(await page.innerText('#character-info'), '');
      await generateCrowd(page, { count: 2, min: 2, max: 2, steps: 2, seed: 1 });
      assert.equal(await bodiesShown(), 0);

      // A character dropped alone: the agents become bodies, the model stays.
      await page.setInputFiles('#file-input', [join(dir, 'my spider.glb')]);
      await page.waitForFunction(() => window.__crowd.character === 'my spider.glb', null, { timeout: 30_000 });
      await noErrors();
      assert.equal(await page.evaluate(() => window.__crowd.model), 'dropped-spider');
      assert.equal(await page.isChecked('#bodies'), true);
      assert.equal(await bodiesShown(), 2);
      assert.equal(await page.innerText('#character-info'), 'Bodies: my spider.glb.');

      // A non-character dropped alone is refused, naming it; the bodies stay.
      await page.setInputFiles('#file-input', [join(dir, 'box.glb')]);
      await page.waitForFunction(() => !document.getElementById('errors').hidden, null, { timeout: 30_000 });
      text = await page.innerText('#errors');
      assert.match(text, /Could not use box\.glb as the agents' character/);
      assert.equal(await character(), 'my spider.glb');
      assert.equal(await bodiesShown(), 2);

      // Model files with a character: it draws the crowd.
      await page.setInputFiles('#file-input', [...model, join(dir, 'my spider.glb')]);
      await page.waitForFunction(() => window.__crowd.status === 'ready' && window.__crowd.character === 'my spider.glb' && document.getElementById('errors').hidden, null, { timeout: 60_000 });
      await generateCrowd(page, { count: 3, min: 2, max: 2, steps: 2, seed: 1 });
      assert.equal(await bodiesShown(), 3);
      assert.deepEqual(page.problems, []);
    },
  },
];

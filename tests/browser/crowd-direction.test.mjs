/**
 * The crowd going somewhere (issue 18): with Direction "common heading" every agent walks a
 * straight line (its root's path fixed by inpainting) turned to one heading; with "toward a
 * target" each agent heads from its spot toward the target point. Checked on the agents' roots as
 * drawn, in the crowd's ground coordinates (core/ground.ts (a, b)).
 */
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { strFromU8, unzipSync } from 'fflate';
import { generateCrowd, openCrowd } from './crowd.test.mjs';

/** Every agent's root ground position (a, b) at frames 0 and f, playback paused. */
async function roots(page, f) {
  const up = await page.evaluate(async () => (await (await fetch(`models/${(await (await fetch('models/index.json')).json()).default}/manifest.json`)).json()).features.up_axis);
  const [ia, ib] = up === 1 ? [2, 0] : [0, 1];
  const at = async (frame) => {
    await page.evaluate((k) => window.__crowdSeek(k), frame);
    await page.waitForFunction((k) => window.__crowd.transport().frame === k, frame);
    await page.waitForTimeout(200); // the next drawn frame poses the agents
    return page.evaluate(([n, a, b]) => Array.from({ length: n }, (_, i) => { const r = window.__crowd.rootOf(i); return [r[a], r[b]]; }), [await page.evaluate(() => window.__crowd.shown), ia, ib]);
  };
  return [await at(0), await at(f)];
}

async function seekable(page) {
  // Pause, then go to frame k with the transport's own keys (Home, then Right k times at Shift: 10).
  await page.click('#play');
  await page.evaluate(() => {
    window.__crowdSeek = (k) => {
      const key = (code, shift) => window.dispatchEvent(new KeyboardEvent('keydown', { code, shiftKey: shift, bubbles: true }));
      key('Home', false);
      for (let i = 0; i < Math.floor(k / 10); i++) key('ArrowRight', true);
      for (let i = 0; i < k % 10; i++) key('ArrowRight', false);
    };
  });
}

const angleDiff = (x, y) => Math.abs(Math.atan2(Math.sin(x - y), Math.cos(x - y)));

export const tests = [
  {
    name: 'crowd: a common heading sends every agent the same way, a target point draws them toward it',
    async run(ctx) {
      const page = await openCrowd(ctx);
      await page.selectOption('#direction', 'heading');
      await page.fill('#direction-heading', '90');
      await generateCrowd(page, { count: 8, min: 3, max: 3, steps: 6, loop: false });
      await seekable(page);
      let [p0, p1] = await roots(page, 60);
      for (let i = 0; i < p0.length; i++) {
        const d = Math.atan2(p1[i][1] - p0[i][1], p1[i][0] - p0[i][0]);
        assert.ok(angleDiff(d, Math.PI / 2) < 0.05, `agent ${i} walks at ${(d * 180 / Math.PI).toFixed(1)}°, not 90°`);
      }
      await page.click('#play');
      await page.selectOption('#direction', 'target');
      await page.fill('#target-a', '0');
      await page.fill('#target-b', '0');
      await generateCrowd(page, { count: 8, min: 3, max: 3, steps: 6, loop: false, seed: 4 });
      await seekable(page);
      [p0, p1] = await roots(page, 60);
      for (let i = 0; i < p0.length; i++) {
        const d0 = Math.hypot(p0[i][0], p0[i][1]), d1 = Math.hypot(p1[i][0], p1[i][1]);
        assert.ok(d1 < d0, `agent ${i} moved away from the target: ${d0.toFixed(1)} -> ${d1.toFixed(1)}`);
      }
      // The zip's placements.json says where every agent was sent.
      const [zip] = await Promise.all([page.waitForEvent('download'), page.click('#download-zip')]);
      const zipPath = join(ctx.tmp, `direction-${zip.suggestedFilename()}`);
      await zip.saveAs(zipPath);
      const placements = JSON.parse(strFromU8(unzipSync(readFileSync(zipPath))['placements.json']));
      assert.equal(placements.agents.length, 8);
      for (const g of placements.agents) assert.deepEqual(g.direction, { kind: 'target', target: [0, 0, 0] });
      assert.equal(await page.locator('#errors').isHidden(), true);
      assert.deepEqual(page.problems, []);
    },
  },
];

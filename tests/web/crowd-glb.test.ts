/**
 * The crowd's GLB zip (web/src/export/crowdGlb.ts): one GLB per agent and placements.json naming
 * them; each GLB validates with no errors and reads back with its agent's placement baked in, at
 * the export frame rate, in place on its spot when asked.
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { unzipSync } from 'fflate';
import { describe, expect, it } from 'vitest';
import { groundIndices, localPoseFromBvh, parseBvh, parseManifest, posePositions, type ExportOptions } from '../../web/src/core';
import { agentExportPose, crowdZip, placementsJson, type ExportAgent } from '../../web/src/export/crowd';
import { crowdGlbZip } from '../../web/src/export/crowdGlb';
import { restPoints } from '../../web/src/export/gltfBody';
import { readBackJoints, validationIssues } from './glb';
import { ROOT, maxAbsDiff } from './util';

const dir = resolve(ROOT, 'web/public/models/spider');
const m = parseManifest(JSON.parse(readFileSync(resolve(dir, 'manifest.json'), 'utf8')));
const clip = parseBvh(readFileSync(resolve(dir, 'clip.bvh'), 'utf8'));
const full = localPoseFromBvh(clip.skeleton, clip.data, clip.frames);

function agent(index: number, start: number, frames: number): ExportAgent {
  const J = full.joints;
  const pose = { frames, joints: J, trans: full.trans.slice(start * J * 3, (start + frames) * J * 3), rots: full.rots.slice(start * J * 9, (start + frames) * J * 9) };
  // Like a generated motion, frame 0's root stands at the ground origin.
  const [ia, ib] = groundIndices(m.features.up_axis), a0 = pose.trans[ia], b0 = pose.trans[ib];
  for (let f = 0; f < frames; f++) { pose.trans[f * J * 3 + ia] -= a0; pose.trans[f * J * 3 + ib] -= b0; }
  return { spec: { index, seed: 4, variant: index, frames, steps: 8, loop: false, closeness: 0 }, pose, cycle: null, placement: { a: 20 * index - 15, b: 7 * index, heading: 1.3 * index } };
}

describe('crowd GLB zip', () => {
  for (const opts of [{ fps: 'clip', inPlace: false, heading: 'keep' }, { fps: 24, inPlace: true, heading: 'remove' }] as ExportOptions[]) {
    it(`${JSON.stringify(opts)}: one valid GLB per agent, placed, named in placements.json`, async () => {
      const agents = [agent(2, 40, 45), agent(0, 0, 60), agent(1, 100, 31)];
      const files = unzipSync(await crowdGlbZip(m, agents, 3, opts));
      const pl = JSON.parse(new TextDecoder().decode(files['placements.json']));
      expect(Object.keys(files).sort()).toEqual([...pl.agents.map((a: { file: string }) => a.file), 'placements.json'].sort());
      expect(pl.agents.map((a: { index: number }) => a.index)).toEqual([0, 1, 2]);
      expect(pl.export).toEqual({ format: 'glb', fps: opts.fps === 'clip' ? 1 / m.frame_time : opts.fps, in_place: opts.inPlace, heading: opts.heading });
      const [ia, ib] = groundIndices(m.features.up_axis), size = restPoints(m.skeleton).size;
      for (const a of pl.agents) {
        const g = agents.find((x) => x.spec.index === a.index)!;
        const bytes = files[a.file], glb = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength) as ArrayBuffer;
        expect((await validationIssues(glb)).errors).toEqual([]);
        const want = agentExportPose(m, g, opts);
        expect(a.frames).toBe(want.pose.frames);
        expect(pl.frame_time).toBeCloseTo(want.frameTime, 12);
        const times = Array.from({ length: want.pose.frames }, (_, f) => f * want.frameTime);
        const back = await readBackJoints(glb, times, m.features.up_axis);
        const wantPos = posePositions(m.skeleton, want.pose);
        expect(maxAbsDiff(back.positions, wantPos)).toBeLessThan(1e-4 * size);
        // The root starts on the placement; in place it stays there.
        const P = back.joints * 3;
        for (let f = 0; f < (opts.inPlace ? times.length : 1); f++) {
          expect(Math.abs(back.positions[f * P + ia] - g.placement.a)).toBeLessThan(1e-4 * size);
          expect(Math.abs(back.positions[f * P + ib] - g.placement.b)).toBeLessThan(1e-4 * size);
        }
      }
    });
  }

  it('the BVH zip follows the same options, and placements.json says a looped agent in place does not travel', () => {
    const opts: ExportOptions = { fps: 24, inPlace: true, heading: 'keep' };
    const agents = [agent(0, 0, 61), { ...agent(1, 10, 40), cycle: { yaw: 0.3, da: 5, db: -2 } }];
    const files = unzipSync(crowdZip(m, agents, 2, undefined, opts));
    const pl = JSON.parse(new TextDecoder().decode(files['placements.json']));
    for (const a of pl.agents) {
      expect(a.file).toMatch(/_24fps_inplace\.bvh$/);
      const back = parseBvh(new TextDecoder().decode(files[a.file]));
      expect(back.frameTime).toBe(1 / 24);
      expect(back.frames).toBe(a.frames);
    }
    expect(pl.agents[0].frames).toBe(Math.round(60 * m.frame_time * 24) + 1);
    expect(pl.agents[1].cycle).toEqual({ turn_degrees: Number((0.3 * 180 / Math.PI).toFixed(6)), move: [0, 0] });
    const travels = placementsJson(m, agents, 2) as { agents: { cycle: unknown }[] };
    expect(travels.agents[1].cycle).toEqual({ turn_degrees: Number((0.3 * 180 / Math.PI).toFixed(6)), move: [5, -2] });
  });
});

/**
 * Export options (web/src/core/exportOptions.ts, resample.ts): resampling keeps the duration and
 * slerps rotations; the BVH written at each export frame rate reads back (core parseBvh) to the
 * FK of the exported pose within 1e-4 of the skeleton's size; "in place" holds the root's ground
 * position at frame 0's and leaves every joint's position relative to the root unchanged (or
 * turned by the removed heading).
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import {
  applyExportOptions, axis_angle_matrix, exportTag, groundIndices, headingAngle, inPlacePose, localPoseFromBvh,
  parseBvh, posePositions, quat_to_matrix, resamplePose, resampleTimes, writeBvh, type LocalPose, type Skeleton,
} from '../../web/src/core';
import { restPoints } from '../../web/src/export/gltfBody';
import { BVH_DIR, ROOT, maxAbsDiff } from './util';

const spider = JSON.parse(readFileSync(resolve(ROOT, 'web/public/models/spider/manifest.json'), 'utf8'));
function clip(path: string): { skeleton: Skeleton; pose: LocalPose; frameTime: number } {
  const p = parseBvh(readFileSync(path, 'latin1'), path);
  return { skeleton: p.skeleton, pose: localPoseFromBvh(p.skeleton, p.data, p.frames), frameTime: p.frameTime };
}
const clips = [
  { label: 'spider', ...clip(resolve(ROOT, 'web/public/models/spider/clip.bvh')), up: 1 as const, headingAxis: spider.features.heading_axis as number[] },
  { label: 'walk-cycle', ...clip(resolve(BVH_DIR, 'BVH-Examples/walk-cycle.bvh')), up: 1 as const, headingAxis: [0, 0, 1] },
];

/** One joint turning about the axis (1, 1, 1)/sqrt 3 at `w` rad per frame and moving 0.5 per frame along X. */
function spinner(F: number, w: number): LocalPose {
  const trans = new Float64Array(F * 3), rots = new Float64Array(F * 9), n = 1 / Math.sqrt(3);
  for (let f = 0; f < F; f++) {
    trans[f * 3] = 0.5 * f;
    const h = (w * f) / 2;
    quat_to_matrix([Math.cos(h), n * Math.sin(h), n * Math.sin(h), n * Math.sin(h)], rots.subarray(f * 9, f * 9 + 9));
  }
  return { frames: F, joints: 1, trans, rots };
}

describe('resampling', () => {
  it('keeps the duration and picks whole input frames exactly (120 -> 30 fps takes every 4th)', () => {
    expect(resampleTimes(121, 1 / 120, 30)).toEqual(Float64Array.from({ length: 31 }, (_, k) => 4 * k));
    expect(resampleTimes(31, 1 / 30, 24).length).toBe(25);
    expect(resampleTimes(1, 1 / 30, 60)).toEqual(new Float64Array([0]));
    expect(() => resampleTimes(10, 1 / 30, 0)).toThrow(/fps/);
  });

  for (const fps of [24, 60, 45]) {
    it(`slerps rotations and blends translations: a steady turn about a skew axis at 30 -> ${fps} fps is the exact turn at every output time`, () => {
      const w = 0.2, pose = spinner(31, w), out = resamplePose(pose, 1 / 30, fps);
      expect(out.frames).toBe(Math.round(fps) + 1);
      const want = spinner(out.frames, (w * 30) / fps);
      expect(maxAbsDiff(out.rots, want.rots)).toBeLessThan(1e-12);
      expect(maxAbsDiff(out.trans, want.trans.map((v) => (v * 30) / fps))).toBeLessThan(1e-12);
    });
  }

  it('the check can fail: blending the rotation matrices instead is off', () => {
    const pose = spinner(3, 1.0), out = resamplePose(pose, 1, 2); // the midpoint between two frames 1 rad apart
    const lerp = pose.rots.subarray(0, 9).map((v, i) => (v + pose.rots[9 + i]) / 2);
    expect(maxAbsDiff(out.rots.subarray(9, 18), lerp)).toBeGreaterThan(0.05);
  });
});

describe('BVH at each export frame rate', () => {
  for (const c of clips) {
    for (const fps of ['clip', 24, 30, 60] as const) {
      it(`${c.label} at ${fps} fps reads back to the FK of every exported frame`, () => {
        const out = applyExportOptions(c.pose, c.frameTime, { upAxis: c.up, headingAxis: c.headingAxis }, { fps, inPlace: false, heading: 'keep' });
        const back = parseBvh(writeBvh(c.skeleton, out.pose, out.frameTime), 'export.bvh');
        expect(back.frameTime).toBe(fps === 'clip' ? c.frameTime : 1 / fps);
        expect(back.frames).toBe(Math.round((c.pose.frames - 1) * c.frameTime * (fps === 'clip' ? 1 / c.frameTime : fps)) + 1);
        const got = posePositions(back.skeleton, localPoseFromBvh(back.skeleton, back.data, back.frames));
        const size = restPoints(c.skeleton).size;
        expect(maxAbsDiff(got, posePositions(c.skeleton, out.pose))).toBeLessThan(1e-4 * size);
        // Output frames at the times of input frames are those frames.
        const src = resampleTimes(c.pose.frames, c.frameTime, fps === 'clip' ? 1 / c.frameTime : fps);
        const orig = posePositions(c.skeleton, c.pose), P = orig.length / c.pose.frames;
        src.forEach((s, k) => {
          if (Number.isInteger(s)) expect(maxAbsDiff(got.subarray(k * P, (k + 1) * P), orig.subarray(s * P, (s + 1) * P))).toBeLessThan(1e-4 * size);
        });
      });
    }
  }
});

describe('in place', () => {
  for (const c of clips) {
    for (const heading of ['keep', 'remove'] as const) {
      it(`${c.label}, heading ${heading}: the root stays at frame 0's ground position, the body moves as before about it`, () => {
        const frame = { upAxis: c.up, headingAxis: c.headingAxis };
        const ip = inPlacePose(c.pose, frame, heading);
        const J = c.pose.joints, F = c.pose.frames, [ia, ib] = groundIndices(c.up), size = restPoints(c.skeleton).size;
        const before = posePositions(c.skeleton, c.pose, false), after = posePositions(c.skeleton, ip, false);
        let travel = 0, turn = 0;
        const th0 = headingAngle(c.pose.rots, 0, c.headingAxis, c.up), R = new Float64Array(9);
        for (let f = 0; f < F; f++) {
          const r = f * J * 3;
          travel = Math.max(travel, Math.hypot(before[r + ia] - before[ia], before[r + ib] - before[ib]));
          expect(after[r + ia]).toBe(before[ia]);
          expect(after[r + ib]).toBe(before[ib]);
          expect(after[r + c.up]).toBeCloseTo(before[r + c.up], 12);
          const th = headingAngle(c.pose.rots, f * J * 9, c.headingAxis, c.up);
          turn = Math.max(turn, Math.abs(Math.atan2(Math.sin(th - th0), Math.cos(th - th0))));
          if (heading === 'remove') {
            const d = headingAngle(ip.rots, f * J * 9, c.headingAxis, c.up) - th0;
            expect(Math.abs(Math.atan2(Math.sin(d), Math.cos(d)))).toBeLessThan(1e-9);
          }
          // Root-relative positions: unchanged, or turned by theta0 - theta_f about the up axis.
          axis_angle_matrix(c.up, heading === 'remove' ? th0 - th : 0, R);
          for (let j = 1; j < J; j++) {
            const o = r + j * 3, rel = [0, 1, 2].map((k) => before[o + k] - before[r + k]);
            for (let k = 0; k < 3; k++) {
              const want = R[k * 3] * rel[0] + R[k * 3 + 1] * rel[1] + R[k * 3 + 2] * rel[2];
              expect(Math.abs(after[o + k] - after[r + k] - want)).toBeLessThan(1e-9 * size);
            }
          }
        }
        // The clip does travel (and the spider turns), so the checks above had something to hold.
        expect(travel).toBeGreaterThan(0.1 * size);
        if (c.label === 'spider') expect(turn).toBeGreaterThan(0.05);
      });
    }
  }

  it('file name tags say the options', () => {
    expect(exportTag({ fps: 'clip', inPlace: false, heading: 'keep' })).toBe('');
    expect(exportTag({ fps: 60, inPlace: true, heading: 'remove' })).toBe('60fps_inplace_fixed');
    expect(exportTag({ fps: 24, inPlace: true, heading: 'keep' })).toBe('24fps_inplace');
  });
});

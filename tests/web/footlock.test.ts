import { describe, expect, it } from 'vitest';
import {
  FootLocker, LEASH, blendFrames, fabrik, findFeet, footLock, holdOffsets, localPoseFromBvh, lockSummary, lockWithFeet, matrix_to_6d,
  plantedFrames, posePoints, swing,
} from '../../web/src/core/index';
import type { Feet, LocalPose, Skeleton } from '../../web/src/core/index';
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { VECTORS, expectClose, flat, goldenSuite } from './util';

goldenSuite('footlock.json', (doc) => {
  const skel = doc.skeleton as Skeleton;
  const C = skel.channels.reduce((s, c) => s + c.length, 0);
  const pose = (rows: number[][]): LocalPose => localPoseFromBvh(skel, flat(rows), rows.length);
  const ref = pose(doc.reference), walk = pose(doc.motion);
  const F = walk.frames, fps = 1 / doc.frame_time, K = skel.names.length + skel.end_sites.length;

  it('finds the same feet: chains, tips, floors and threshold', () => {
    const feet = findFeet(skel, posePoints(skel, ref).points, ref.frames, 1, fps) as Feet;
    expect(typeof feet).toBe('object');
    expect(feet.legs.map((l) => l.chain)).toEqual(doc.feet.legs.map((l: any) => l.chain));
    expect(feet.legs.map((l) => l.points)).toEqual(doc.feet.legs.map((l: any) => l.points));
    expectClose(feet.legs.flatMap((l) => l.floors), flat(doc.feet.legs.map((l: any) => l.floors)), 1e-7, 'floors');
    expect(Math.abs(feet.threshold - doc.feet.threshold)).toBeLessThan(1e-7);
  });

  it('plants, holds and blends the same frames', () => {
    const feet = findFeet(skel, posePoints(skel, ref).points, ref.frames, 1, fps) as Feet;
    const { points } = posePoints(skel, walk);
    expect(blendFrames(fps)).toBe(doc.blend_frames);
    const masks = plantedFrames(points, F, K, feet, fps);
    feet.legs.forEach((leg, li) => {
      expect(Array.from(masks[li])).toEqual(flat(doc.planted[li]));
      const P = leg.points.length, p = new Float64Array(F * P * 3);
      for (let t = 0; t < F; t++) leg.points.forEach((k, i) => { for (let a = 0; a < 3; a++) p[(t * P + i) * 3 + a] = points[(t * K + k) * 3 + a]; });
      const { offset, weight } = holdOffsets(p, masks[li], F, P, blendFrames(fps), doc.leash * feet.threshold);
      expectClose(offset, flat(doc.offsets[li]), 1e-6, `leg ${li} offsets`);
      expectClose(weight, flat(doc.weights[li]), 1e-9, `leg ${li} weights`);
    });
  });

  it('locks the walk as Python does: points and leg rotations within 1e-6', () => {
    const { pose: locked, report } = footLock(skel, walk, doc.frame_time, 1, ref);
    expect(report.applied).toBe(true);
    expect(report.message).toBe(doc.report.message);
    expect(Math.abs(report.planted - doc.report.planted)).toBeLessThan(1e-9);
    expect(Math.abs(report.reach_error - doc.report.reach_error)).toBeLessThan(1e-6);
    expectClose(posePoints(skel, locked).points, flat(doc.locked_points), 1e-6, 'locked points');
    const J = skel.names.length, R = new Float64Array(F * doc.chain_joints.length * 9);
    for (let t = 0; t < F; t++) doc.chain_joints.forEach((j: number, k: number) => R.set(locked.rots.subarray((t * J + j) * 9, (t * J + j) * 9 + 9), (t * doc.chain_joints.length + k) * 9));
    expectClose(matrix_to_6d(R), flat(doc.locked_rotations_6d), 1e-6, 'leg rotations (6D)');
  });

  it('leaves the root and every joint off the legs exactly as they were', () => {
    const { pose: locked } = footLock(skel, walk, doc.frame_time, 1, ref);
    const J = skel.names.length, legs = new Set<number>(doc.chain_joints);
    for (let t = 0; t < F; t++) {
      for (let j = 0; j < J; j++) {
        if (legs.has(j)) continue;
        for (let k = 0; k < 9; k++) expect(locked.rots[(t * J + j) * 9 + k]).toBe(walk.rots[(t * J + j) * 9 + k]);
      }
    }
    expect(Array.from(locked.trans)).toEqual(Array.from(walk.trans));
    expect(C).toBe(doc.motion[0].length);
  });

  it('FABRIK and swing match Python', () => {
    for (const c of doc.fabrik) {
      const Q = new Float64Array(flat(c.Q));
      fabrik(Q, flat(c.lengths), flat(c.target));
      expectClose(Q, flat(c.solved), 1e-8, 'fabrik');
    }
    const R = new Float64Array(9);
    for (const c of doc.swing) {
      swing(c.a, c.b, R);
      expectClose(R, flat(c.R), 1e-9, `swing ${c.a} -> ${c.b}`);
    }
  });

  it('says why and returns the motion unchanged: no feet, never planted', () => {
    const cases: [string, LocalPose, LocalPose, 1 | 2][] = [
      ['sliding_reference', walk, walk, 1],
    ];
    for (const [name, motion, reference, up] of cases) {
      const out = footLock(skel, motion, doc.frame_time, up, reference);
      expect(out.report.applied).toBe(false);
      expect(out.report.message).toBe(doc.unchanged[name]);
      expect(out.pose).toBe(motion);
    }
    const high = walk.trans.slice();
    for (let t = 0; t < F; t++) high[t * skel.names.length * 3 + 1] += 30;
    const flying = { ...walk, trans: high };
    const out = footLock(skel, flying, doc.frame_time, 1, ref);
    expect(out.report.message).toBe(doc.unchanged.never_planted);
    expect(out.pose).toBe(flying);
  });

  it('locks the creature turned Z-up (up axis 2) as Python does', () => {
    const z = doc.z_up, zs = z.skeleton as Skeleton;
    const zPose = (rows: number[][]): LocalPose => localPoseFromBvh(zs, flat(rows), rows.length);
    const { pose: locked, report } = footLock(zs, zPose(z.motion), doc.frame_time, 2, zPose(z.reference));
    expect(report.applied).toBe(z.report.applied);
    expect(report.message).toBe(z.report.message);
    expectClose(posePoints(zs, locked).points, flat(z.locked_points), 1e-6, 'Z-up locked points');
  });
});

/** The golden vectors' creature: its skeleton, the walk to lock and the stepping reference. */
function creature(): { doc: any; skel: Skeleton; walk: LocalPose; ref: LocalPose } {
  const doc = JSON.parse(readFileSync(resolve(VECTORS, 'footlock.json'), 'utf8'));
  const skel = doc.skeleton as Skeleton;
  return { doc, skel, walk: localPoseFromBvh(skel, flat(doc.motion), doc.motion.length),
    ref: localPoseFromBvh(skel, flat(doc.reference), doc.reference.length) };
}

describe('FootLocker and lockSummary', () => {
  it('lock each motion once, give a locked pose back as it is, and say what was held or why not', () => {
    const { doc, skel, walk, ref } = creature();
    const locker = new FootLocker(skel, doc.frame_time, 1, ref);
    const a = locker.lock(walk), b = locker.lock({ ...walk });
    expect(a.pose.rots).toBe(b.pose.rots); // a copy of the pose shares its lock
    expect(locker.lock(a.pose).pose).toBe(a.pose); // a locked pose comes back as it is
    expect(lockSummary([a.report, b.report])).toMatch(/^Lock feet: 3 feet, planted on \d+% of their frames \(2 of 2 motions\)\.$/);
    const sliding = new FootLocker(skel, doc.frame_time, 1, walk).lock(walk);
    expect(sliding.pose).toBe(walk);
    expect(lockSummary([sliding.report, sliding.report])).toBe(
      `Lock feet does not apply: ${doc.unchanged.sliding_reference.replace(/^foot locking does not apply: /, '')}.`);
    expect(lockSummary([])).toBe('');
  });

  it('hands the reference\'s feet to a worker and takes back the lock it computed, without locking again', () => {
    const { doc, skel, walk, ref } = creature();
    const locker = new FootLocker(skel, doc.frame_time, 1, ref);
    const feet = locker.referenceFeet() as Feet;
    expect(typeof feet).toBe('object');
    expect(locker.referenceFeet()).toBe(feet); // found once
    const worker = lockWithFeet(skel, walk, doc.frame_time, structuredClone(feet)); // what the worker does with the sent copy
    expect(worker.pose.rots).toEqual(locker.lock({ ...walk, rots: walk.rots.slice() }).pose.rots); // the same lock as the page's own
    const fresh = new FootLocker(skel, doc.frame_time, 1, ref), raw = { ...walk, rots: walk.rots.slice() };
    fresh.adopt(raw, worker.pose.rots, worker.report);
    expect(fresh.lock(raw).pose.rots).toBe(worker.pose.rots); // adopted, not computed again
    expect(fresh.lock(raw).report).toBe(worker.report);
    expect(new FootLocker(skel, doc.frame_time, 1).referenceFeet()).toBeNull(); // no reference: each motion's own feet
    expect(new FootLocker(skel, doc.frame_time, 1, walk).referenceFeet()).toMatch(/^foot locking does not apply/);
  });
});

describe('footLock on its own', () => {
  it('keeps a planted tip still where it landed and never writes NaN', () => {
    const { doc, skel, walk, ref } = creature();
    const { pose: locked } = footLock(skel, walk, doc.frame_time, 1, ref, 100 * LEASH); // no leash: every planted tip held
    expect(locked.rots.every(Number.isFinite)).toBe(true);
    const K = skel.names.length + skel.end_sites.length, pts = posePoints(skel, locked).points;
    const before = posePoints(skel, walk).points;
    const feet = findFeet(skel, posePoints(skel, ref).points, ref.frames, 1, 1 / doc.frame_time) as Feet;
    const masks = plantedFrames(before, walk.frames, K, feet, 1 / doc.frame_time);
    let slideLocked = 0, slideRaw = 0;
    feet.legs.forEach((leg, li) => leg.points.forEach((k, i) => {
      const P = leg.points.length;
      for (let t = 0; t + 1 < walk.frames; t++) {
        if (!masks[li][t * P + i] || !masks[li][(t + 1) * P + i]) continue;
        const d = (a: Float64Array) => Math.hypot(a[((t + 1) * K + k) * 3] - a[(t * K + k) * 3], a[((t + 1) * K + k) * 3 + 2] - a[(t * K + k) * 3 + 2]);
        slideLocked += d(pts); slideRaw += d(before);
      }
    }));
    expect(slideRaw).toBeGreaterThan(10);
    expect(slideLocked).toBeLessThan(0.05 * slideRaw);
  });
});

import { describe, expect, it } from 'vitest';
import { contenders, coverage_of, coverage_reference, kept_takes, novelty_of, prepare_take, localPoseFromBvh, patched_nn, take_coverage, take_novelty, take_seed } from '../../web/src/core/index';
import type { LocalPose, Skeleton } from '../../web/src/core/index';
import { expectClose, flat, goldenSuite } from './util';

goldenSuite('takes.json', (doc) => {
  const skel = doc.skeleton as Skeleton;
  const pose = (rows: number[][]): LocalPose => localPoseFromBvh(skel, flat(rows), rows.length);
  const ref = coverage_reference(skel, pose(doc.reference.channels), doc.reference.frame_time, doc.up_axis);

  it('measures every take\'s coverage of the clip as the trainer does (resampled, turned, partial, different, too short)', () => {
    const got = doc.takes.map((t: any) => take_coverage(ref, pose(t.channels), t.frame_time));
    expectClose(got, doc.coverage, 1e-9, 'coverage');
  });

  it('measures every take\'s novelty against the clip as the trainer does', () => {
    const got = doc.takes.map((t: any) => take_novelty(ref, pose(t.channels), t.frame_time));
    expectClose(got, doc.novelty, 1e-6, 'novelty');
    expect(got[4]).toBe(-1); // too short for a patch
  });

  it('measures both from a take prepared once, as the worker does, with the same numbers', () => {
    const prepared = doc.takes.map((t: any) => prepare_take(ref, pose(t.channels), t.frame_time));
    expect(prepared[4]).toBeNull(); // too short: nothing to prepare
    expectClose(prepared.map((p: any) => coverage_of(ref, p)), doc.coverage, 1e-9, 'coverage');
    expectClose(prepared.map((p: any) => novelty_of(ref, p)), doc.novelty, 1e-6, 'novelty');
  });

  it('gives the same coverage, to the last bit, with the windows turned once (each pair summed from its last frame first) or as they are compared', () => {
    const slow = coverage_reference(skel, pose(doc.reference.channels), doc.reference.frame_time, doc.up_axis, 0);
    expect(slow.windows).toBeUndefined(); // turned by the first coverage_of, not at load
    for (const t of doc.takes) {
      const p = pose(t.channels);
      const fast = coverage_of(ref, prepare_take(ref, p, t.frame_time));
      expect(coverage_of(slow, prepare_take(slow, p, t.frame_time))).toBe(fast);
      expect(coverage_of(ref, prepare_take(ref, p, t.frame_time), 0)).toBe(fast); // the take's windows over the budget
    }
    expect(slow.windows).toBeNull();
    expect(ref.windows).not.toBeNull();
  });

  it('finds the same patched nearest neighbour', () => {
    const { cost, tmin, value } = doc.patched_nn;
    expectClose([patched_nn(Float64Array.from(flat(cost)), cost.length, cost[0].length, tmin)], [value], 1e-12, 'patched_nn');
  });

  it('sees the same contenders and keeps the same take of each motion', () => {
    expect(contenders(doc.table, doc.near)).toEqual(doc.contenders);
    expect(kept_takes(doc.table, doc.table_novelty, doc.near)).toEqual(doc.kept);
  });

  it('draws take j with the same seed', () => {
    for (const { seed, seeds } of doc.take_seed) expect(seeds.map((_: number, j: number) => take_seed(seed, j))).toEqual(seeds);
  });
});

describe('take_coverage', () => {
  goldenSuite('takes.json', (doc) => {
    const skel = doc.skeleton as Skeleton;
    const clip = localPoseFromBvh(skel, flat(doc.reference.channels), doc.reference.channels.length);
    const ref = coverage_reference(skel, clip, doc.reference.frame_time, 1);

    it('is 1 for the clip itself and falls when the take is shifted in time by half the clip', () => {
      expect(take_coverage(ref, clip, doc.reference.frame_time)).toBe(1);
      const half = doc.reference.channels.slice(30);
      const c = take_coverage(ref, localPoseFromBvh(skel, flat(half), half.length), doc.reference.frame_time);
      expect(c).toBeGreaterThan(0);
      expect(c).toBeLessThan(1);
    });

    it('finds a turned, moved copy of the clip no more novel than a fraction of a rest size, and a stepping creature more novel', () => {
      const walk = localPoseFromBvh(skel, flat(doc.takes[1].channels), doc.takes[1].channels.length);
      const step = localPoseFromBvh(skel, flat(doc.takes[3].channels), doc.takes[3].channels.length);
      expect(take_novelty(ref, clip, doc.reference.frame_time)).toBeLessThan(1e-9);
      expect(take_novelty(ref, step, doc.reference.frame_time)).toBeGreaterThan(10 * take_novelty(ref, walk, doc.takes[1].frame_time));
    });

    it('rejects a take of another skeleton', () => {
      const other: LocalPose = { frames: 40, joints: 3, trans: new Float64Array(40 * 9), rots: new Float64Array(40 * 27) };
      expect(() => take_coverage(ref, other, doc.reference.frame_time)).toThrow(/joints/);
    });
  });
});

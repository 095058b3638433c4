import { describe, expect, it } from 'vitest';
import { axis_angle_matrix } from '../../web/src/core';
import { groundIndices } from '../../web/src/core';
import { Placer, footprintOfTrack, placedCentre, rootTrack, type Footprint } from '../../web/src/pages/crowd/placement';

/** Footprints like a mixed crowd: walkers (long strips ahead of them) and dancers (their spot). */
function footprints(n: number): Footprint[] {
  return Array.from({ length: n }, (_, i) => (i % 3 === 0 ? { ca: 0, cb: 0, radius: 20 } : { ca: 40 + (i % 7) * 5, cb: 3, radius: 60 + (i % 5) * 4 }));
}

function overlapsAny(p: Placer): string | null {
  for (let i = 0; i < p.count; i++) {
    for (let j = i + 1; j < p.count; j++) {
      const fi = p.footprints[i]!, fj = p.footprints[j]!;
      const [xi, yi] = placedCentre(fi, p.placements[i]!), [xj, yj] = placedCentre(fj, p.placements[j]!);
      const d = Math.hypot(xi - xj, yi - yj);
      if (d < fi.radius + fj.radius - 1e-9) return `agents ${i} and ${j}: centres ${d} apart, radii ${fi.radius} + ${fj.radius}`;
    }
  }
  return null;
}

describe('crowd placement', () => {
  it('500 agents of mixed footprints do not overlap', () => {
    const p = new Placer(7, 500);
    footprints(500).forEach((fp, i) => p.place(i, fp));
    expect(overlapsAny(p)).toBeNull();
    expect(p.placements.every((q) => q && q.heading >= 0 && q.heading < 2 * Math.PI)).toBe(true);
  });

  it('a seed gives the same crowd; another seed a different one', () => {
    const run = (seed: number) => {
      const p = new Placer(seed, 60);
      footprints(60).forEach((fp, i) => p.place(i, fp));
      return p.placements.map((q) => [q!.a, q!.b, q!.heading]);
    };
    expect(run(3)).toEqual(run(3));
    const a = run(3), b = run(4);
    expect(a.filter((q, i) => q[0] === b[i][0]).length).toBe(0);
  });

  it('grows the disc when it is too crowded, and keeps the preferred spot when it is free', () => {
    const p = new Placer(1, 200, { density: 0.9, attempts: 5 });
    footprints(200).forEach((fp, i) => p.place(i, fp));
    expect(overlapsAny(p)).toBeNull();
    const first = 20 * Math.sqrt(200 / 0.9); // the first disc, from agent 0's footprint (radius 20)
    expect(p.discRadius).toBeGreaterThan(first);
    // Re-placing agent 5 with its old spot preferred keeps it; a clashing preference is refused.
    const old = p.placements[5]!;
    expect(p.place(5, p.footprints[5]!, old)).toEqual(old);
    const clash = p.place(6, p.footprints[6]!, p.placements[7]!);
    expect(clash).not.toEqual(p.placements[7]);
    expect(overlapsAny(p)).toBeNull();
  });

  it('footprint: the circle around the track box, widened by the body radius', () => {
    const fp = footprintOfTrack([0, 0, 10, 0, 10, 4, 0, 4], 1);
    expect(fp.ca).toBe(5);
    expect(fp.cb).toBe(2);
    expect(fp.radius).toBeCloseTo(Math.hypot(5, 2) + 1, 12);
  });

  it('ground axes turn like axis_angle_matrix(up, heading) and rootTrack reads them', () => {
    for (const up of [1, 2] as const) {
      const [ia, ib] = groundIndices(up), R = axis_angle_matrix(up, 0.7);
      const v = [0, 0, 0];
      v[ia] = 1; // unit a turns to (cos, sin) in (a, b)
      const a = R[ia * 3] * v[0] + R[ia * 3 + 1] * v[1] + R[ia * 3 + 2] * v[2];
      const b = R[ib * 3] * v[0] + R[ib * 3 + 1] * v[1] + R[ib * 3 + 2] * v[2];
      expect(a).toBeCloseTo(Math.cos(0.7), 12);
      expect(b).toBeCloseTo(Math.sin(0.7), 12);
      const trans = new Float64Array(2 * 2 * 3); // 2 frames, 2 joints
      trans[3 * 2 + ia] = 5; trans[3 * 2 + ib] = -2; // frame 1, root
      expect(Array.from(rootTrack(trans, 2, 2, up))).toEqual([0, 0, 5, -2]);
    }
  });
});

import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { flat, VECTORS } from './util';
import { clip_travel, parseManifest } from '../../web/src/core';
import { aim, straightWalk, travelAngle } from '../../web/src/pages/crowd/direction';
import { Placer, placedCentre } from '../../web/src/pages/crowd/placement';

const m = parseManifest(JSON.parse(readFileSync(resolve(VECTORS, 'tiny', 'manifest.json'), 'utf8')), 'tiny/manifest.json');
const clip = Float32Array.from(flat(JSON.parse(readFileSync(resolve(VECTORS, 'sdedit.json'), 'utf8')).run.clip));

describe('the crowd\'s direction', () => {
  it('a common heading turns every walker the same way; a target turns each toward it from where it stands', () => {
    const own = 0.3, fp = { ca: 2, cb: 0, radius: 1.5 }; // a walker's footprint: ahead of its origin along a
    const same = new Placer(7, 12), toward = new Placer(7, 12), H = 1.2, T = [50, -20];
    const turn = aim({ kind: 'heading', heading: H }, own)!, target = aim({ kind: 'target', a: T[0], b: T[1] }, own)!;
    for (let i = 0; i < 12; i++) {
      expect(same.place(i, fp, undefined, 0, turn).heading).toBeCloseTo(H - own, 12);
      const p = toward.place(i, fp, undefined, 0, target);
      const [x, y] = placedCentre(fp, p);
      // travelling at own + heading from the footprint's centre: straight at the target
      expect(Math.cos(p.heading + own - Math.atan2(T[1] - y, T[0] - x))).toBeCloseTo(1, 12);
    }
    expect(aim({ kind: 'mill' }, own)).toBeNull();
  });

  it('travelAngle is the direction from the first to the last root position', () => {
    expect(travelAngle([0, 0, 1, 1, 2, 2])).toBeCloseTo(Math.PI / 4, 12);
    expect(travelAngle([1, 1, 1, -3])).toBeCloseTo(-Math.PI / 2, 12);
  });

  it('straightWalk fixes the root path of a line at the clip\'s own speed, and needs a clip that travels', () => {
    const walk = straightWalk(m, clip), L = 20, r = walk(L), C = m.features.num_channels;
    expect(r.x_known.length).toBe(C * L);
    expect(walk(L)).toBe(r); // cached per length
    const vel = m.features.slices.find((s) => s.kind === 'root_velocity')!, { mean, std } = m.normalization;
    const { perFrame, phi } = clip_travel(m, clip);
    for (let i = 0; i < L; i++) {
      const vs = r.x_known[vel.offset * L + i] * std[vel.offset] + mean[vel.offset], vf = r.x_known[(vel.offset + 1) * L + i] * std[vel.offset + 1] + mean[vel.offset + 1];
      expect(Math.hypot(vs, vf)).toBeCloseTo(perFrame, 4);
      expect(Math.atan2(vs, vf)).toBeCloseTo(phi, 4); // the clip's own travel direction in its heading frame
    }
    expect(() => straightWalk(m, null)).toThrow();
  });
});

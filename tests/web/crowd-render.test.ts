import { describe, expect, it } from 'vitest';
import { writeBone } from '../../web/src/view/crowdRenderer';

/** Column-major 4x4 times (x, y, z, 1). */
function apply(m: Float32Array, o: number, p: number[]): number[] {
  return [0, 1, 2].map((r) => m[o + r] * p[0] + m[o + 4 + r] * p[1] + m[o + 8 + r] * p[2] + m[o + 12 + r]);
}

describe('crowd bone matrices', () => {
  it('stretch the unit cylinder from one point to the other, with a proper rotation and the radius kept', () => {
    const cases = [[0, 0, 0, 1, 2, 3], [5, 5, 5, 5, 9, 5], [1, 2, 3, 1, -4, 3.5], [-2, 0, 1, 3, 0.1, -1], [0, 0, 0, 0, 0, 0]];
    for (const c of cases) {
      const pts = Float32Array.from(c), m = new Float32Array(32);
      writeBone(m, 16, pts, 0, 3);
      const a = apply(m, 16, [0, -0.5, 0]), b = apply(m, 16, [0, 0.5, 0]);
      for (let k = 0; k < 3; k++) {
        expect(a[k]).toBeCloseTo(c[k], 5);
        expect(b[k]).toBeCloseTo(c[3 + k], 5);
      }
      // Columns x and z are unit, and x, y, z are orthogonal with z = x cross y (no mirroring).
      const x = [m[16], m[17], m[18]], y = [m[20], m[21], m[22]], z = [m[24], m[25], m[26]];
      const dot = (u: number[], v: number[]) => u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
      expect(dot(x, x)).toBeCloseTo(1, 6);
      expect(dot(z, z)).toBeCloseTo(1, 6);
      expect(dot(x, y)).toBeCloseTo(0, 5);
      expect(dot(y, z)).toBeCloseTo(0, 5);
      const cross = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
      expect(dot(cross, z)).toBeGreaterThan(0);
      expect(Array.from(m.subarray(0, 16)).every((v) => v === 0)).toBe(true); // wrote only its own 16 values
    }
  });
});

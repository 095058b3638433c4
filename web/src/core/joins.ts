/**
 * Seamless joins of an inpainted motion by inertialization (offset blending; Bollo,
 * "Inertialization: High-Performance Animation Transitions in Gears of War", GDC 2018):
 * shared/DIFFUSION.md "Conditioning by inpainting", "Joins". The Python twin is
 * trainer/learn/inpaint_joins.py, same names; vectors: shared/vectors/inpaint.json `joins`.
 *
 * After output smoothing and putting the fixed values back, and before decoding, every join
 * between a run of fixed frames and generated frames gets an offset on its GENERATED side only,
 * per channel, in normalized feature space; fixed values are never changed (a selection):
 * - a kept run ends at frame k: target `z[k] + v`, `v = z[k] - z[k - 1]` (a one-frame run, a
 *   keyframe: `v = (z[k + 1] - z[k - 1]) / 2` from its generated neighbours, or the one
 *   neighbour's step at the motion's ends); generated frames k + j get `d * ease((j - 1) / W)`,
 *   `d = target - z[k + 1]`; mirrored for generated frames entering a kept run;
 * - `ease(u) = 1 - (10 u^3 - 15 u^4 + 6 u^5)` on [0, 1], 0 beyond;
 * - `W = width` (join_width: receptive_field - 1) toward the motion's ends, `min(width, n - 1)` in
 *   a gap of n generated frames closed on both sides; offsets of one gap's two joins add.
 * Not circular: a seamless loop's wrap is not blended.
 */
import { inpaint_x0, type Known } from './inpaint';
import type { Manifest } from './manifest';

/** Frames an offset takes to fade: receptive_field - 1 of the manifest's network (at least 1). */
export function join_width(m: Pick<Manifest, 'model'>): number {
  return Math.max(1, m.model.receptive_field - 1);
}

/** 1 - smootherstep(u) on [0, 1], 0 beyond 1: 1 at u = 0, 0 at u = 1, zero slope at both ends. */
export function ease(u: number): number {
  const s = Math.min(1, Math.max(0, u));
  return 1 - s * s * s * (10 - 15 * s + 6 * s * s);
}

/** The step through a one-frame run at k, from its generated neighbours (x: one channel, L values from o). */
function singleStep(x: ArrayLike<number>, o: number, L: number, k: number): number {
  if (k > 0 && k < L - 1) return 0.5 * (x[o + k + 1] - x[o + k - 1]);
  if (k === 0 && L >= 3) return x[o + 2] - x[o + 1];
  if (k === L - 1 && L >= 3) return x[o + L - 2] - x[o + L - 3];
  return 0;
}

/**
 * The offsets (L) of one channel: values x[o .. o + L), fixed where on[o + i] > 0.5; 0 on fixed
 * frames. Written into off (length L, zeroed here).
 */
export function row_offsets(x: ArrayLike<number>, on: ArrayLike<number>, o: number, L: number, width: number,
  off: Float64Array = new Float64Array(L)): Float64Array {
  off.fill(0);
  const runs: [number, number][] = [];
  for (let i = 0; i < L; i++) {
    if (on[o + i] > 0.5 && (i === 0 || !(on[o + i - 1] > 0.5))) runs.push([i, i]);
    if (on[o + i] > 0.5) runs[runs.length - 1][1] = i;
  }
  runs.forEach(([s, e], r) => {
    if (e + 1 < L) { // a kept run ends, generated frames follow up to the next run (or the end)
      const next = r + 1 < runs.length ? runs[r + 1][0] : L, n = next - e - 1;
      const W = next === L ? width : Math.min(width, n - 1);
      if (W >= 1) {
        const v = e > s ? x[o + e] - x[o + e - 1] : singleStep(x, o, L, e);
        const d = x[o + e] + v - x[o + e + 1];
        for (let j = 1; j <= Math.min(W, n); j++) off[e + j] += d * ease((j - 1) / W);
      }
    }
    if (s > 0) { // a generated run enters a kept run at s
      const prev = r > 0 ? runs[r - 1][1] : -1, n = s - prev - 1;
      const W = prev === -1 ? width : Math.min(width, n - 1);
      if (W >= 1) {
        const v = e > s ? x[o + s + 1] - x[o + s] : singleStep(x, o, L, s);
        const d = x[o + s] - v - x[o + s - 1];
        for (let j = 1; j <= Math.min(W, n); j++) off[s - j] += d * ease((j - 1) / W);
      }
    }
  });
  return off;
}

/**
 * z (B, C, L) or (C, L), flattened, after smoothing and the fixed values put back: each join's
 * offset added on its generated side, in place (or into out). Values where mask > 0.5 are z's own,
 * bit for bit, and so is every value whose offset is 0. width: join_width.
 */
export function blend_joins(z: Float32Array, mask: ArrayLike<number>, L: number, width: number,
  out: Float32Array = z): Float32Array {
  const n = z.length;
  if (mask.length !== n || out.length !== n || !(Number.isInteger(L) && L >= 1) || n % L !== 0) {
    throw new Error(`blend_joins: z has ${z.length} values, mask ${mask.length}, out ${out.length}; expected one (B, C, L) shape with L = ${L}`);
  }
  if (out !== z) out.set(z);
  if (!(width >= 1)) return out;
  const off = new Float64Array(L);
  for (let o = 0; o < n; o += L) {
    let some = false, all = true;
    for (let i = 0; i < L; i++) {
      if (mask[o + i] > 0.5) some = true;
      else all = false;
    }
    if (!some || all) continue;
    row_offsets(z, mask, o, L, width, off);
    for (let i = 0; i < L; i++) if (!(mask[o + i] > 0.5) && off[i] !== 0) out[o + i] = z[o + i] + off[i];
  }
  return out;
}

/**
 * After output smoothing, in place: the fixed values put back (z = mask * x_known + (1 - mask) * z),
 * then the joins blended. The worker calls this where it restores the fixed values.
 */
export function restore_and_blend(z: Float32Array, known: Known, L: number, width: number): Float32Array {
  inpaint_x0(z, known, z);
  return blend_joins(z, known.mask, L, width);
}

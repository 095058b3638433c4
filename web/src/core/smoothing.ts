/**
 * Temporal smoothing of sampled features: port of trainer/learn/smoothing.py (same weights, same edge
 * rule), applied to the sampler's result before decoding.
 *
 * Weights w[i] = exp(-i^2 / (2 sigma^2)) for |i| <= r = ceil(3 sigma), divided by their sum;
 * frames past the ends repeat the end frame, or wrap around when `circular` (seamless loops).
 *
 * smoothing_for(sampling, variety): the sigma a run at that variety uses, as trainer/learn/smoothing.py:
 * manifest sampling.smoothing_by_variety ([[variety, sigma], ...] by rising variety) read piecewise
 * linearly in the variety and held at its ends; without it sampling.smoothing, else 0.
 */

/** Sigma in frames for sampling at `variety` (0..1) with a manifest's `sampling` object. */
export function smoothing_for(sampling: { smoothing?: number; smoothing_by_variety?: number[][] } | undefined, variety = 1): number {
  const table = sampling?.smoothing_by_variety;
  if (!table || table.length === 0) return sampling?.smoothing ?? 0;
  if (variety <= table[0][0]) return table[0][1];
  for (let i = 1; i < table.length; i++) {
    const [v0, s0] = table[i - 1], [v1, s1] = table[i];
    if (variety <= v1) return s0 + ((s1 - s0) * (variety - v0)) / (v1 - v0);
  }
  return table[table.length - 1][1];
}

/** (2r + 1) normalized weights, r = ceil(3 sigma) frames. */
export function gaussianWeights(sigma: number): Float64Array {
  const r = Math.ceil(3 * sigma);
  const w = new Float64Array(2 * r + 1);
  let sum = 0;
  for (let i = -r; i <= r; i++) {
    w[i + r] = Math.exp(-(i * i) / (2 * sigma * sigma));
    sum += w[i + r];
  }
  for (let k = 0; k < w.length; k++) w[k] /= sum;
  return w;
}

/**
 * Smooth rows of length L (any number of rows: z is (rows, L) C-order, e.g. (B, C, L)) along
 * time; sigma in frames, 0 = no change. Returns a new array of z's type.
 */
export function smoothTime<A extends Float32Array | Float64Array>(z: A, L: number, sigma: number, circular = false): A {
  const out = z.slice() as A;
  if (!(sigma > 0) || L < 2) return out;
  const w = gaussianWeights(sigma);
  const r = (w.length - 1) / 2;
  const rows = z.length / L;
  for (let row = 0; row < rows; row++) {
    const base = row * L;
    for (let i = 0; i < L; i++) {
      let acc = 0;
      for (let k = -r; k <= r; k++) {
        let j = i + k;
        if (circular) j = ((j % L) + L) % L;
        else j = j < 0 ? 0 : j >= L ? L - 1 : j;
        acc += w[k + r] * z[base + j];
      }
      out[base + i] = acc;
    }
  }
  return out;
}

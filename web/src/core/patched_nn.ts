/**
 * GANimator's patched nearest neighbour, a port of trainer/motion/metrics.py patched_nn: the
 * global diversity the takes' novelty is (core/takes.ts take_novelty).
 *
 * cost (L, Lt) row-major: the cost of generated frame i against clip frame j. The generated motion
 * is cut into consecutive segments of at least `tmin` frames; a segment gen[l:i] is aligned with
 * some clip piece clip[k:k + i - l] and costs sum_m cost[l + m, k + m]. Returns the cheapest total
 * over all cuts and alignments divided by L.
 *
 * Dynamic programming over diagonals d = k - l, as the Python: with A[i, d] the sum of the first i
 * entries of diagonal d, g(i) = min_d (A[i, d] + min over admitted l <= i - tmin, l >= -d of
 * (g(l) - A[l, d])), the inner minimum kept as a running one. Only the last tmin + 1 rows of A are
 * held. The sums run in the Python's order, so the same cost table gives the same value.
 */
export function patched_nn(cost: Float64Array, L: number, Lt: number, tmin: number): number {
  if (L < tmin || Lt < tmin) throw new Error(`patched nearest neighbour needs both motions at least ${tmin} frames long, got ${L} and ${Lt}`);
  if (cost.length !== L * Lt) throw new Error(`patched_nn: a cost table of ${cost.length} values for ${L} x ${Lt} frames`);
  const D = L + Lt - 1, shift = L - 1; // diagonal d = q - shift, q in [0, D)
  const ring = Array.from({ length: tmin + 1 }, () => new Float64Array(D)); // A[i] in ring[i % (tmin + 1)]
  const g = new Float64Array(L + 1).fill(Infinity);
  g[0] = 0;
  const best = new Float64Array(D).fill(Infinity);
  for (let i = 1; i <= L; i++) {
    const prev = ring[(i - 1) % (tmin + 1)], row = ring[i % (tmin + 1)], m = i - 1;
    for (let q = 0; q < D; q++) {
      const j = m + q - shift;
      row[q] = prev[q] + (j >= 0 && j < Lt ? cost[m * Lt + j] : 0);
    }
    if (i < tmin) continue;
    const l = i - tmin;
    if (Number.isFinite(g[l])) {
      const Al = ring[l % (tmin + 1)];
      for (let q = Math.max(0, shift - l); q < D; q++) { // d >= -l
        const c = g[l] - Al[q];
        if (c < best[q]) best[q] = c;
      }
    }
    let gi = Infinity;
    const last = Math.min(D - 1, Lt - i + shift); // d <= Lt - i
    for (let q = 0; q <= last; q++) {
      const c = row[q] + best[q];
      if (c < gi) gi = c;
    }
    g[i] = gi;
  }
  return g[L] / L;
}

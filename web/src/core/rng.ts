/**
 * Seeded, counter-based noise exactly as shared/DIFFUSION.md "Seeded noise" defines it, so the
 * browser and trainer/learn/rng.py draw the same numbers: uniform() matches Python bit for bit,
 * gaussian() to the last few ulps of the platform's log/cos/sin.
 *
 * Any element of any stream is computed directly from (seed, n); nothing is stateful.
 */

const GOLDEN = 0x6d2b79f5; // mulberry32 increment
/** Seed step between the samples of a batch (trainer/learn/rng.py SAMPLE_MIX). */
export const SAMPLE_MIX = 0x9e3779b9;
const TWO32 = 4294967296;

/** One step of mulberry32 from state a, in 32-bit unsigned arithmetic; returns 0 .. 2^32-1. */
export function mix32(a: number): number {
  a = (a + GOLDEN) | 0;
  let t = Math.imul(a ^ (a >>> 15), 1 | a);
  t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
  return (t ^ (t >>> 14)) >>> 0;
}

/** The n-th uniform of a stream, n = 0, 1, 2, ...: mix32((seed + n * 0x6D2B79F5) mod 2^32) / 2^32, in [0, 1). */
export function uniform(seed: number, n: number): number {
  // imul keeps the low 32 bits of the product, which is all the mod 2^32 needs (also for n >= 2^32).
  return mix32((seed + Math.imul(n % TWO32, GOLDEN)) >>> 0) / TWO32;
}

/** The n-th standard normal of a stream: Box-Muller on the uniform pair (2m, 2m + 1), m = floor(n / 2). */
export function gaussian(seed: number, n: number): number {
  const m = Math.floor(n / 2);
  const u1 = uniform(seed, 2 * m), u2 = uniform(seed, 2 * m + 1);
  const r = Math.sqrt(-2 * Math.log(1 - u1));
  return n % 2 === 0 ? r * Math.cos(2 * Math.PI * u2) : r * Math.sin(2 * Math.PI * u2);
}

/** Seed of sample b of a batch generated with user seed S: mix32((S + b * 0x9E3779B9) mod 2^32). */
export function sampleSeed(seed: number, b: number): number {
  return mix32((seed + Math.imul(b, SAMPLE_MIX)) >>> 0);
}

/**
 * Noise of draw k (k = 0: the starting x_T; k >= 1: the k-th step's noise) of one sample, shape
 * (C, L) C-order: out[c * L + i] = gaussian(seedB, k * C * L + c * L + i). Computes each
 * Box-Muller pair once; allocates nothing.
 */
export function fillNoise(out: Float32Array, seedB: number, k: number, C: number, L: number): void {
  const size = C * L;
  if (out.length < size) throw new Error(`fillNoise: out has ${out.length} elements, needs C * L = ${size}`);
  const base = k * size;
  let i = 0;
  if (base % 2 === 1) {
    out[0] = gaussian(seedB, base);
    i = 1;
  }
  for (; i + 1 < size; i += 2) {
    const n = base + i; // even
    const u1 = uniform(seedB, n), u2 = uniform(seedB, n + 1);
    const r = Math.sqrt(-2 * Math.log(1 - u1));
    const a = 2 * Math.PI * u2;
    out[i] = r * Math.cos(a);
    out[i + 1] = r * Math.sin(a);
  }
  if (i < size) out[i] = gaussian(seedB, base + i);
}

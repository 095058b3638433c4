import { describe, expect, it } from 'vitest';
import { fillNoise, gaussian, mix32, sampleSeed, uniform } from '../../web/src/core';
import { expectClose, goldenSuite } from './util';

/** The published mulberry32 generator (Tommy Ettinger), written independently of rng.ts. */
function mulberry32(seed: number): () => number {
  let a = seed >>> 0;
  return () => {
    let t = (a += 0x6d2b79f5);
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return (t ^ (t >>> 14)) >>> 0;
  };
}

describe('rng: definitions of shared/DIFFUSION.md', () => {
  it('uniform(seed, n) is output n of mulberry32(seed), divided by 2^32', () => {
    for (const seed of [0, 1, 12345, 0xffffffff]) {
      const g = mulberry32(seed);
      for (let n = 0; n < 200; n++) expect(uniform(seed, n)).toBe(g() / 4294967296);
    }
  });

  it('mix32 of the first mulberry32 state', () => {
    expect(mix32(0)).toBe(mulberry32(0)());
    expect(mix32(0)).toBe(1144304738); // the first output of mulberry32(0)
  });

  it('uniform stays correct for counters past 2^32 / 0x6D2B79F5 (modular arithmetic)', () => {
    const n = 3_000_000_123; // n * 0x6D2B79F5 is far beyond 2^53
    const state = Number((BigInt(99) + BigInt(n) * 0x6d2b79f5n) % 2n ** 32n);
    expect(uniform(99, n)).toBe(mix32(state) / 4294967296);
  });

  it('gaussian is Box-Muller on the pair of uniforms', () => {
    for (const n of [0, 1, 10, 11, 1001]) {
      const m = Math.floor(n / 2);
      const r = Math.sqrt(-2 * Math.log(1 - uniform(3, 2 * m)));
      const a = 2 * Math.PI * uniform(3, 2 * m + 1);
      expect(gaussian(3, n)).toBe(n % 2 ? r * Math.sin(a) : r * Math.cos(a));
    }
  });

  it('sampleSeed(S, b) = mix32((S + b * 0x9E3779B9) mod 2^32)', () => {
    const S = 4000000000;
    for (let b = 0; b < 5; b++) {
      expect(sampleSeed(S, b)).toBe(mix32(Number((BigInt(S) + BigInt(b) * 0x9e3779b9n) % 2n ** 32n)));
    }
  });

  it('fillNoise(k) is element k*C*L + c*L + i of the stream, odd and even starts alike', () => {
    for (const [C, L, k] of [[3, 5, 0], [3, 5, 1], [3, 5, 2], [4, 6, 3], [1, 1, 7]]) {
      const out = new Float32Array(C * L);
      fillNoise(out, 42, k, C, L);
      const want = Array.from({ length: C * L }, (_, n) => Math.fround(gaussian(42, k * C * L + n)));
      expectClose(out, want, 0, `C=${C} L=${L} k=${k}`);
    }
  });

  it('the noise has the moments of a standard normal', () => {
    const out = new Float32Array(200000);
    fillNoise(out, 1, 0, 1, out.length);
    let s = 0, s2 = 0;
    for (const v of out) { s += v; s2 += v * v; }
    expect(Math.abs(s / out.length)).toBeLessThan(0.01);
    expect(Math.abs(s2 / out.length - 1)).toBeLessThan(0.01);
  });
});

goldenSuite('sampler.json', (doc) => {
  for (const seed of Object.keys(doc.rng)) {
    it(`seed ${seed}: uniform bit for bit, gaussian, sample seeds`, () => {
      const v = doc.rng[seed];
      const s = Number(seed);
      expect(v.uniform.map((_: number, n: number) => uniform(s, n))).toEqual(v.uniform);
      expectClose(v.gaussian.map((_: number, n: number) => gaussian(s, n)), v.gaussian, 1e-12, 'gaussian');
      expect(v.sample_seed.map((_: number, b: number) => sampleSeed(s, b))).toEqual(v.sample_seed);
    });
  }
});

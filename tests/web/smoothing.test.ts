import { describe, expect, it } from 'vitest';
import { gaussianWeights, smoothTime, smoothing_for } from '../../web/src/core/index';
import { flat, goldenSuite, maxAbsDiff } from './util';

goldenSuite('smoothing.json', (doc) => {
  const z = new Float64Array(flat(doc.z));
  const L = doc.shape[doc.shape.length - 1];
  for (const c of doc.cases) {
    it(`sigma ${c.sigma}: weights, edge and circular match Python`, () => {
      expect(maxAbsDiff(gaussianWeights(c.sigma), flat(c.weights))).toBeLessThan(1e-9);
      expect(maxAbsDiff(smoothTime(z, L, c.sigma), flat(c.edge))).toBeLessThan(1e-9);
      expect(maxAbsDiff(smoothTime(z, L, c.sigma, true), flat(c.circular))).toBeLessThan(1e-9);
    });
  }
  it('smoothing_for reads the same sigma per variety as Python, with and without a table', () => {
    expect(doc.smoothing_for.length).toBeGreaterThan(10);
    for (const c of doc.smoothing_for) expect(Math.abs(smoothing_for(c.sampling, c.variety) - c.sigma)).toBeLessThan(1e-12);
  });
});

describe('smoothTime', () => {
  it('keeps constants and the mean of a circular signal, and sigma 0 changes nothing', () => {
    const L = 16;
    const constant = new Float32Array(2 * L).fill(3.5);
    expect(maxAbsDiff(smoothTime(constant, L, 1.5), Array.from(constant))).toBeLessThan(1e-6);
    const wave = new Float64Array(L).map((_, i) => Math.sin((2 * Math.PI * i) / L) + 1);
    const s = smoothTime(wave, L, 1, true);
    const mean = (a: ArrayLike<number>) => Array.from(a).reduce((p, v) => p + v, 0) / a.length;
    expect(Math.abs(mean(s) - mean(wave))).toBeLessThan(1e-12);
    expect(Math.max(...s)).toBeLessThan(Math.max(...wave));
    expect(Array.from(smoothTime(wave, L, 0))).toEqual(Array.from(wave));
  });
});

import { describe, expect, it } from 'vitest';
import { ddim_step, makeDiffusion, p_sample, q_sample, respaced_timesteps } from '../../web/src/core';
import { expectClose, goldenSuite } from './util';

const cosine = makeDiffusion({ schedule: 'cosine', timesteps: 1000, prediction: 'x0' });

describe('diffusion: schedule', () => {
  it('cosine: alphas_cumprod follows f(t)/f(0) and falls from ~1 to ~0', () => {
    const s = 0.008, f = (u: number) => Math.cos(((u + s) / (1 + s)) * Math.PI / 2) ** 2;
    // Unclipped steps multiply out to the closed form.
    expect(Math.abs(cosine.alphas_cumprod[499] - f(500 / 1000) / f(0))).toBeLessThan(1e-12);
    expect(cosine.alphas_cumprod[0]).toBeGreaterThan(0.9999);
    expect(cosine.alphas_cumprod[999]).toBeLessThan(1e-6);
    for (let t = 1; t < 1000; t++) expect(cosine.alphas_cumprod[t]).toBeLessThan(cosine.alphas_cumprod[t - 1]);
    expect(Math.max(...cosine.betas)).toBe(0.999); // the last beta is clipped
  });

  it('posterior coefficients: t = 0 returns x0, and the clipped log variance copies t = 1', () => {
    expect(cosine.alphas_cumprod_prev[0]).toBe(1);
    expect(cosine.posterior_mean_coef1[0]).toBeCloseTo(1, 12);
    expect(cosine.posterior_mean_coef2[0]).toBe(0);
    expect(cosine.posterior_variance[0]).toBe(0);
    expect(cosine.posterior_log_variance_clipped[0]).toBe(cosine.posterior_log_variance_clipped[1]);
    expect(cosine.posterior_log_variance_clipped[7]).toBe(Math.log(cosine.posterior_variance[7]));
  });

  it('linear: betas from 0.1 / T to 20 / T', () => {
    const lin = makeDiffusion({ schedule: 'linear', timesteps: 1000, prediction: 'x0' });
    expect(lin.betas[0]).toBeCloseTo(1e-4, 15);
    expect(lin.betas[999]).toBe(0.02);
    expect(lin.betas[500] - lin.betas[499]).toBeCloseTo((0.02 - 1e-4) / 999, 15);
  });

  it('respaced_timesteps spans 0..T-1 and rejects impossible step counts', () => {
    expect(respaced_timesteps(1000, 1)).toEqual([999]);
    expect(respaced_timesteps(1000, 2)).toEqual([0, 999]);
    expect(respaced_timesteps(10, 4)).toEqual([0, 3, 6, 9]);
    expect(respaced_timesteps(1000, 3)).toEqual([0, 500, 999]); // 499.5 rounds up
    expect(() => respaced_timesteps(10, 11)).toThrow(/from 1 to T = 10/);
    expect(() => respaced_timesteps(10, 0)).toThrow();
  });
});

describe('diffusion: steps', () => {
  const x0 = Float32Array.from([0.5, -1, 2, 0.25]);
  const noise = Float32Array.from([1, 0.5, -0.5, -2]);

  it('q_sample is sqrt(ab) x0 + sqrt(1 - ab) noise', () => {
    const ab = cosine.alphas_cumprod[300];
    const want = Array.from(x0, (v, i) => Math.fround(Math.sqrt(ab) * v + Math.sqrt(1 - ab) * noise[i]));
    expectClose(q_sample(cosine, x0, 300, noise), want, 0, 'q_sample');
  });

  it('DDIM with the true x0 and eta = 0 lands on q_sample(x0, t_prev) of the same eps', () => {
    const xt = q_sample(cosine, x0, 600, noise);
    const prev = ddim_step(cosine, xt, x0, 600, 300, 0, new Float32Array(0));
    expectClose(prev, q_sample(cosine, x0, 300, noise), 1e-5, 'x_300');
    // The last step returns x0 exactly.
    expectClose(ddim_step(cosine, prev, x0, 300, -1, 0, new Float32Array(0)), x0, 0, 'last step');
    // In place (out = xt) gives the same numbers.
    const buf = xt.slice();
    ddim_step(cosine, buf, x0, 600, 300, 0, new Float32Array(0), buf);
    expectClose(buf, prev, 0, 'in place');
  });

  it('DDIM with eta > 0 adds sigma * noise, and sigma follows the formula', () => {
    const xt = q_sample(cosine, x0, 600, noise);
    const z = Float32Array.from([1, 1, 1, 1]);
    const a = ddim_step(cosine, xt, x0, 600, 300, 1, z);
    const ab = cosine.alphas_cumprod[600], abp = cosine.alphas_cumprod[300];
    const sigma = Math.sqrt((1 - abp) / (1 - ab)) * Math.sqrt(1 - ab / abp);
    const want = Array.from(x0, (v, i) => {
      const eps = (xt[i] - Math.sqrt(ab) * v) / Math.sqrt(1 - ab);
      return Math.sqrt(abp) * v + Math.sqrt(1 - abp - sigma * sigma) * eps + sigma;
    });
    expectClose(a, want, 1e-6, 'eta = 1');
  });

  it('p_sample: posterior mean plus exp(0.5 log var) noise, no noise at t = 0', () => {
    const xt = q_sample(cosine, x0, 10, noise);
    const out = p_sample(cosine, xt, x0, 10, noise);
    const sd = Math.exp(0.5 * cosine.posterior_log_variance_clipped[10]);
    const want = Array.from(x0, (v, i) => cosine.posterior_mean_coef1[10] * v + cosine.posterior_mean_coef2[10] * xt[i] + sd * noise[i]);
    expectClose(out, want, 1e-6, 'p_sample t=10');
    expectClose(p_sample(cosine, xt, x0, 0, new Float32Array(0)), x0, 1e-6, 'p_sample t=0');
  });

  it('rejects a timestep outside 0..T-1', () => {
    expect(() => q_sample(cosine, x0, 1000, noise)).toThrow(/from 0 to 999/);
  });
});

goldenSuite('sampler.json', (doc) => {
  const names = ['betas', 'alphas_cumprod', 'alphas_cumprod_prev', 'posterior_variance',
    'posterior_log_variance_clipped', 'posterior_mean_coef1', 'posterior_mean_coef2'] as const;
  for (const key of ['schedule', 'schedule_linear']) {
    it(`${key}: every array at the checked t`, () => {
      const v = doc[key];
      const d = makeDiffusion(v.describe);
      for (const n of names) {
        const got = v.t.map((t: number) => d[n][t]);
        // Relative: log variances are large negative numbers; the file keeps 12 digits.
        const scale = v[n].map((e: number) => Math.max(1, Math.abs(e)));
        expectClose(got.map((g: number, i: number) => g / scale[i]), v[n].map((e: number, i: number) => e / scale[i]), 1e-10, `${key}.${n}`);
      }
    });
  }
  it('respaced timesteps', () => {
    const r = doc.respaced_timesteps;
    expect(respaced_timesteps(r.T, 5)).toEqual(r.K5);
    expect(respaced_timesteps(r.T, 1)).toEqual(r.K1);
    expect(respaced_timesteps(r.T, 50)).toEqual(r.K50);
  });
});

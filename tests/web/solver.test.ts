import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import {
  clipOffset, clipWindow, ddim_step, defaultSampler, dpmpp2m_step, fillNoise, half_log_snr, loopNet, makeDiffusion, ortNet, parseManifest, q_sample,
  sample, sampleSeed, sampleTimesteps, solver_timesteps, varietyStep, type Net,
} from '../../web/src/core';
import { expectClose, flat, goldenSuite, VECTORS } from './util';

const diff = makeDiffusion({ schedule: 'cosine', timesteps: 1000, prediction: 'x0' });

/** A stand-in network, nonlinear per element (so samples stay independent). */
const squash: Net = async (x, t) => {
  const out = new Float32Array(x.length), a = Math.sqrt(diff.alphas_cumprod[t[0]]);
  for (let i = 0; i < x.length; i++) out[i] = Math.tanh(a * x[i]);
  return out;
};

describe('DPM-Solver++(2M) with a stub network', () => {
  const C = 2, L = 6;

  it('visits min(steps, t0 + 1) timesteps, one network call each, from t0 (or T - 1) down to 0', async () => {
    expect(sampleTimesteps(diff, { steps: 5, mode: 'dpmpp2m' })).toEqual([999, 749, 500, 250, 0]);
    expect(sampleTimesteps(diff, { steps: 5, mode: 'dpmpp2m', startStep: 600 })).toEqual([600, 450, 300, 150, 0]);
    expect(solver_timesteps(1000, 50, 10)).toEqual([10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0]);
    expect(() => solver_timesteps(1000, 0)).toThrow(/steps/);
    const seen: number[] = [];
    const net: Net = async (x, t, B, C2, L2) => { seen.push(t[0]); return squash(x, t, B, C2, L2); };
    await sample(net, diff, C, { batch: 1, frames: L, steps: 7, mode: 'dpmpp2m', seed: 3, startStep: 950, startX0: new Float32Array(C * L) });
    expect(seen).toEqual(solver_timesteps(1000, 7, 950));
  });

  it('its first step is DDIM\'s, and 2 calls are exactly 2-step DDIM', async () => {
    const x = Float32Array.from({ length: 12 }, (_, i) => Math.sin(i + 1)), x0 = Float32Array.from({ length: 12 }, (_, i) => Math.cos(i));
    expectClose(dpmpp2m_step(diff, x, x0, null, -1, 700, 500), ddim_step(diff, x, x0, 700, 500, 0, new Float32Array(0)), 1e-6, 'first step');
    expectClose(dpmpp2m_step(diff, x, x0, x0, 900, 700, 500), ddim_step(diff, x, x0, 700, 500, 0, new Float32Array(0)), 1e-6, 'prev = x0');
    const a = await sample(squash, diff, C, { batch: 2, frames: L, steps: 2, mode: 'dpmpp2m', seed: 1 });
    const b = await sample(squash, diff, C, { batch: 2, frames: L, steps: 2, mode: 'ddim', seed: 1 });
    expectClose(a, b, 0, '2 calls');
    const c = await sample(squash, diff, C, { batch: 2, frames: L, steps: 8, mode: 'dpmpp2m', seed: 1 });
    const d = await sample(squash, diff, C, { batch: 2, frames: L, steps: 8, mode: 'ddim', seed: 1 });
    expect(Math.max(...c.map((v, i) => Math.abs(v - d[i])))).toBeGreaterThan(1e-4); // the second order changes 8 calls
  });

  it('is deterministic given the seed, and sample b does not depend on the batch size', async () => {
    const one = await sample(squash, diff, C, { batch: 1, frames: L, steps: 6, mode: 'dpmpp2m', seed: 5 });
    const three = await sample(squash, diff, C, { batch: 3, frames: L, steps: 6, mode: 'dpmpp2m', seed: 5 });
    expectClose(three.subarray(0, C * L), one, 0, 'sample 0');
    expectClose(await sample(squash, diff, C, { batch: 1, frames: L, steps: 6, mode: 'dpmpp2m', seed: 5 }), one, 0, 'again');
  });

  it('keeps its own copy of the previous x0: a looped net that reuses its output array gives the same result', async () => {
    // loopNet with pad 0 passes through; pad 2 reuses one output buffer across calls
    const circular: Net = async (x, t, B, C2, L2) => squash(x, t, B, C2, L2); // elementwise, so padding does not change it
    const plain = await sample(circular, diff, C, { batch: 2, frames: L, steps: 8, mode: 'dpmpp2m', seed: 2 });
    const looped = await sample(loopNet(circular, 2), diff, C, { batch: 2, frames: L, steps: 8, mode: 'dpmpp2m', seed: 2 });
    expectClose(looped, plain, 0, 'looped');
  });
});

describe('the model\'s default sampler (trainer/learn/sample.py default_sampler)', () => {
  it('is the calibrated sampler and steps; another sampler gets 50; without a calibration DDIM 50', () => {
    expect(defaultSampler({ sampling: { sampler: 'dpmpp2m', steps: 8 } })).toEqual({ mode: 'dpmpp2m', steps: 8 });
    expect(defaultSampler({ sampling: { sampler: 'dpmpp2m', steps: 8 } }, 'ddim')).toEqual({ mode: 'ddim', steps: 50 });
    expect(defaultSampler({ sampling: { steps: 20 } })).toEqual({ mode: 'ddim', steps: 20 });
    expect(defaultSampler({})).toEqual({ mode: 'ddim', steps: 50 });
  });

  it('the distilled student runs the steps it was trained for, and visits DDIM\'s timesteps', () => {
    const student = { model: { student: { file: 'student.onnx', steps: 8 } } };
    expect(defaultSampler({ ...student, sampling: { sampler: 'distilled', steps: 8 } })).toEqual({ mode: 'distilled', steps: 8 });
    expect(defaultSampler({ ...student, sampling: { sampler: 'dpmpp2m', steps: 15 } }, 'distilled')).toEqual({ mode: 'distilled', steps: 8 });
    const solver = { sampler: 'dpmpp2m' as const, steps: 15 }; // a distilled folder's count on its own network
    expect(defaultSampler({ ...student, sampling: { sampler: 'distilled', steps: 8, solver } }, 'dpmpp2m')).toEqual({ mode: 'dpmpp2m', steps: 15 });
    expect(defaultSampler({ ...student, sampling: { sampler: 'distilled', steps: 8, solver } }, 'ddim')).toEqual({ mode: 'ddim', steps: 50 });
    expect(defaultSampler({ ...student, sampling: { sampler: 'distilled', steps: 8 } }, 'dpmpp2m')).toEqual({ mode: 'dpmpp2m', steps: 50 });
    for (const startStep of [undefined, 950, 300]) {
      expect(sampleTimesteps(diff, { steps: 8, mode: 'distilled', startStep })).toEqual(sampleTimesteps(diff, { steps: 8, mode: 'ddim', startStep }));
    }
  });
});

goldenSuite('solver.json', (doc) => {
  const manifestPath = resolve(VECTORS, 'tiny', 'manifest.json');

  async function tiny() {
    ort.env.wasm.numThreads = 1;
    const m = parseManifest(JSON.parse(readFileSync(manifestPath, 'utf8')), manifestPath);
    const session = await ort.InferenceSession.create(readFileSync(resolve(VECTORS, 'tiny', 'model.onnx')));
    return { m, net: ortNet(ort, session, m), d: makeDiffusion(m.diffusion) };
  }

  it('half log-SNR and the timesteps match Python', () => {
    doc.half_log_snr.t.forEach((t: number, i: number) => expect(half_log_snr(diff, t)).toBeCloseTo(doc.half_log_snr.value[i], 9));
    for (const g of doc.solver_timesteps) expect(solver_timesteps(g.T, g.steps, g.t_start ?? undefined)).toEqual(g.ts);
  });

  it('a 5-call run of the tiny model from noise matches Python within 1e-4', async () => {
    const { net, d } = await tiny();
    const r = doc.run, x0s: Float32Array[] = [], states: Float32Array[] = [];
    const spy: Net = async (x, t, b, c, l) => { states.push(x.slice()); const y = await net(x, t, b, c, l); x0s.push(y.slice()); return y; };
    const z = await sample(spy, d, r.channels, { batch: r.batch, frames: r.frames, steps: r.steps, mode: 'dpmpp2m', seed: r.seed });
    expect(x0s.length).toBe(r.timesteps.length);
    for (const s of r.first_calls) {
      expectClose(x0s[s.k - 1], flat(s.x0), 1e-4, `call ${s.k} x0`);
      expectClose(states[s.k], flat(s.x_next), 1e-4, `state after call ${s.k}`);
    }
    expectClose(z, flat(r.final), 1e-4, 'final');
  });

  it('a 5-call run from the clip noised to variety 0.5 (SDEdit) matches Python within 1e-4', async () => {
    const { m, net, d } = await tiny();
    const r = doc.run, sd = doc.sdedit, C = r.channels, L = r.frames, B = r.batch;
    const clip = Float32Array.from(flat(JSON.parse(readFileSync(resolve(VECTORS, 'sdedit.json'), 'utf8')).run.clip));
    const F = clip.length / C, x0 = new Float32Array(B * C * L);
    for (let b = 0; b < B; b++) clipWindow(clip, C, F, L, clipOffset(sampleSeed(r.seed, b), F), x0, b * C * L);
    const t0 = varietyStep(sd.variety, m.diffusion.timesteps)!;
    expect(t0).toBe(sd.t0);
    expect(sampleTimesteps(d, { steps: r.steps, mode: 'dpmpp2m', startStep: t0 })).toEqual(sd.timesteps);
    const noise = new Float32Array(B * C * L);
    for (let b = 0; b < B; b++) fillNoise(noise.subarray(b * C * L, (b + 1) * C * L), sampleSeed(r.seed, b), 0, C, L);
    expectClose(q_sample(d, x0, t0, noise), flat(sd.x_start), 1e-5, 'x_start');
    const z = await sample(net, d, C, { batch: B, frames: L, steps: r.steps, mode: 'dpmpp2m', seed: r.seed, startStep: t0, startX0: x0 });
    expectClose(z, flat(sd.final), 1e-4, 'final');
  });

  it('the distilled sampler from that start is DDIM with eta 0 (eta asked is ignored), as Python\'s', async () => {
    const { net, d } = await tiny();
    const r = doc.run, ds = doc.distilled, C = r.channels, L = r.frames, B = r.batch;
    const clip = Float32Array.from(flat(JSON.parse(readFileSync(resolve(VECTORS, 'sdedit.json'), 'utf8')).run.clip));
    const F = clip.length / C, x0 = new Float32Array(B * C * L);
    for (let b = 0; b < B; b++) clipWindow(clip, C, F, L, clipOffset(sampleSeed(r.seed, b), F), x0, b * C * L);
    expect(sampleTimesteps(d, { steps: ds.steps, mode: 'distilled', startStep: ds.t0 })).toEqual(ds.timesteps);
    let calls = 0;
    const counted: Net = async (x, t, b, c, l) => { calls++; return net(x, t, b, c, l); };
    const z = await sample(counted, d, C, { batch: B, frames: L, steps: ds.steps, mode: 'distilled', eta: 1, seed: r.seed, startStep: ds.t0, startX0: x0 });
    expect(calls).toBe(ds.timesteps.length);
    expectClose(z, flat(ds.final), 1e-4, 'final');
  });
});

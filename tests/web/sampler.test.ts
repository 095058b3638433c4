import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import {
  checkModelIO, ddim_step, decode, denormalize, fillNoise, fk, makeDiffusion, normalize, ortNet, parseManifest, posePositions,
  q_sample, sample, sampleSeed, sampleTimesteps, type Net,
} from '../../web/src/core';
import { expectClose, flat, goldenSuite, VECTORS } from './util';

const diff = makeDiffusion({ schedule: 'cosine', timesteps: 1000, prediction: 'x0' });

/** A stand-in network that shrinks x_t toward 0, per element (so samples stay independent). */
const shrink: Net = async (x, t) => {
  const out = new Float32Array(x.length);
  const a = Math.sqrt(diff.alphas_cumprod[t[0]]);
  for (let i = 0; i < x.length; i++) out[i] = 0.5 * a * x[i];
  return out;
};

describe('sampler with a stub network', () => {
  const C = 3, L = 8;

  it('visits the respaced steps from T-1 down, and t0 then the steps below it for SDEdit', () => {
    expect(sampleTimesteps(diff, { steps: 5, mode: 'ddim' })).toEqual([999, 749, 500, 250, 0]);
    expect(sampleTimesteps(diff, { steps: 5, mode: 'ddim', startStep: 600 })).toEqual([600, 500, 250, 0]);
    expect(sampleTimesteps(diff, { steps: 5, mode: 'ancestral' }).length).toBe(1000);
  });

  it('DDIM eta = 0: the net sees x_T = draw 0 first, and the result is the last x0', async () => {
    const seen: number[][] = [];
    let last: Float32Array = new Float32Array(0);
    const net: Net = async (x, t, B, C2, L2) => {
      seen.push([t[0], B, C2, L2]);
      if (seen.length === 1) {
        const want = new Float32Array(C * L);
        fillNoise(want, sampleSeed(9, 1), 0, C, L);
        expectClose(x.subarray(C * L), want, 0, 'x_T of sample 1');
      }
      last = await shrink(x, t, B, C2, L2);
      return last;
    };
    const out = await sample(net, diff, C, { batch: 2, frames: L, steps: 4, mode: 'ddim', seed: 9 });
    expect(seen).toEqual([[999, 2, C, L], [666, 2, C, L], [333, 2, C, L], [0, 2, C, L]]);
    expectClose(out, last, 0, 'result is the final x0');
  });

  it('sample b of a seed is the same whatever the batch size', async () => {
    const one = await sample(shrink, diff, C, { batch: 1, frames: L, steps: 6, mode: 'ddim', eta: 1, seed: 5 });
    const three = await sample(shrink, diff, C, { batch: 3, frames: L, steps: 6, mode: 'ddim', eta: 1, seed: 5 });
    expectClose(three.subarray(0, C * L), one, 0, 'sample 0');
    const other = await sample(shrink, diff, C, { batch: 1, frames: L, steps: 6, mode: 'ddim', eta: 1, seed: 6 });
    expect(Math.abs(other[0] - one[0])).toBeGreaterThan(1e-6);
  });

  it('DDIM eta > 0: step k adds sigma times noise draw k', async () => {
    const xs: Float32Array[] = [];
    const net: Net = async (x, t, B, C2, L2) => { xs.push(x.slice()); return shrink(x, t, B, C2, L2); };
    await sample(net, diff, C, { batch: 1, frames: L, steps: 3, mode: 'ddim', eta: 1, seed: 4 });
    const [t0, t1] = sampleTimesteps(diff, { steps: 3, mode: 'ddim' });
    const z = new Float32Array(C * L);
    fillNoise(z, sampleSeed(4, 0), 1, C, L);
    const want = ddim_step(diff, xs[0], await shrink(xs[0], Float32Array.of(t0), 1, C, L), t0, t1, 1, z);
    expectClose(xs[1], want, 0, 'state after step 1');
  });

  it('ancestral: T steps, progress reported after each', async () => {
    const ticks: number[] = [];
    const out = await sample(shrink, diff, C, { batch: 1, frames: L, steps: 0, mode: 'ancestral', seed: 1, onStep: (d, n) => { if (d % 250 === 0) ticks.push(d, n); } });
    expect(ticks).toEqual([250, 1000, 500, 1000, 750, 1000, 1000, 1000]);
    expect(out.every(Number.isFinite)).toBe(true);
  });

  it('SDEdit: x_t0 = q_sample(startX0, t0, draw 0)', async () => {
    const x0 = Float32Array.from({ length: C * L }, (_, i) => Math.sin(i));
    let first: Float32Array | null = null;
    const net: Net = async (x, t, B, C2, L2) => { first ??= x.slice(); return shrink(x, t, B, C2, L2); };
    await sample(net, diff, C, { batch: 1, frames: L, steps: 10, mode: 'ddim', seed: 3, startStep: 300, startX0: x0 });
    const noise = new Float32Array(C * L);
    fillNoise(noise, sampleSeed(3, 0), 0, C, L);
    expectClose(first!, q_sample(diff, x0, 300, noise), 0, 'x_t0');
    await expect(sample(net, diff, C, { batch: 1, frames: L, steps: 10, mode: 'ddim', seed: 3, startStep: 300 })).rejects.toThrow(/startX0/);
  });

  it('an abort stops within one step with an AbortError', async () => {
    const ctl = new AbortController();
    let calls = 0;
    const net: Net = async (x, t, B, C2, L2) => { if (++calls === 3) ctl.abort(); return shrink(x, t, B, C2, L2); };
    const run = sample(net, diff, C, { batch: 1, frames: L, steps: 50, mode: 'ddim', seed: 1, signal: ctl.signal });
    await expect(run).rejects.toMatchObject({ name: 'AbortError' });
    expect(calls).toBe(3);
  });

  it('normalize and denormalize are inverse per channel', () => {
    const m = { features: { num_channels: 2 }, normalization: { mean: [1, -2], std: [2, 0.5] } } as any;
    const x = Float64Array.from([1, 3, 5, -2, -1.5, -3]); // B = 1, C = 2, L = 3
    const z = normalize(m, x, 1, 3);
    expectClose(z, [0, 1, 2, 0, 1, -2], 0, 'z');
    expectClose(denormalize(m, z, 1, 3), x, 1e-6, 'x');
  });
});

goldenSuite('sampler.json', (doc) => {
  const run = doc.run;
  const manifestPath = resolve(VECTORS, 'tiny', 'manifest.json');
  const modelPath = resolve(VECTORS, 'tiny', 'model.onnx');

  async function tinyNet() {
    ort.env.wasm.numThreads = 1;
    const m = parseManifest(JSON.parse(readFileSync(manifestPath, 'utf8')), manifestPath);
    const session = await ort.InferenceSession.create(readFileSync(modelPath));
    return { m, session, net: ortNet(ort, session, m) };
  }

  it('the tiny model agrees with its manifest', async () => {
    const { m, session } = await tinyNet();
    const shapes = session.inputMetadata.map((i) => ('shape' in i ? [...i.shape] : []));
    expect(checkModelIO(m, [...session.inputNames], [...session.outputNames], shapes)).toEqual([]);
    expect(m.features.num_channels).toBe(run.channels);
  });

  it('initial noise and the first step noise of every sample', () => {
    const C = run.channels, L = run.frames, n = C * L;
    expect(Array.from({ length: run.batch }, (_, b) => sampleSeed(run.seed, b))).toEqual(run.sample_seeds);
    const buf = new Float32Array(n);
    for (const [k, key] of [[0, 'initial_noise'], [1, 'ancestral_step1_noise']] as const) {
      for (let b = 0; b < run.batch; b++) {
        fillNoise(buf, run.sample_seeds[b], k, C, L);
        expectClose(buf, flat(run[key][b]), 1e-6, `${key} sample ${b}`);
      }
    }
  });

  it('DDIM: the first steps (net x0 and next state) and the whole 5-step run, decoded and through FK', async () => {
    const { m, net } = await tinyNet();
    const C = run.channels, L = run.frames, B = run.batch;
    const steps: { t: number; x0: Float32Array }[] = [];
    const spy: Net = async (x, t, b, c, l) => { const y = await net(x, t, b, c, l); steps.push({ t: t[0], x0: y.slice() }); return y; };
    const z = await sample(spy, makeDiffusion(m.diffusion), C, { batch: B, frames: L, steps: run.ddim_steps, mode: 'ddim', eta: run.eta, seed: run.seed });
    for (const s of run.ddim_first_steps) {
      expect(steps[s.k - 1].t).toBe(s.t);
      expectClose(steps[s.k - 1].x0, flat(s.x0), 1e-4, `ddim step ${s.k} x0`);
    }
    const x = denormalize(m, z, B, L);
    for (let b = 0; b < B; b++) {
      const f = run.final[b];
      expectClose(z.subarray(b * C * L, (b + 1) * C * L), flat(f.z), 1e-4, `z of sample ${b}`);
      const xb = x.subarray(b * C * L, (b + 1) * C * L);
      const pose = decode(m, xb, L);
      const J = pose.joints;
      const root = Array.from({ length: L }, (_, i) => Array.from(pose.trans.subarray(i * J * 3, i * J * 3 + 3))).flat();
      const scale = Math.max(1, ...flat(f.fk_positions).map(Math.abs));
      expectClose(root, flat(f.root_translation), 1e-4 * scale, `root translation of sample ${b}`);
      const six: number[] = [];
      for (let i = 0; i < L * J; i++) {
        const r = pose.rots.subarray(i * 9, i * 9 + 9);
        six.push(r[0], r[3], r[6], r[1], r[4], r[7]);
      }
      expectClose(six, flat(f.rotations_6d), 1e-4, `rotations of sample ${b}`);
      expectClose(posePositions(m.skeleton, pose), flat(f.fk_positions), 1e-4 * scale, `FK of sample ${b}`);
      expect(fk(m.skeleton.parents, pose).pos.length).toBe(L * J * 3);
    }
  });

  it('ancestral: the first three steps', async () => {
    const { m, net } = await tinyNet();
    const C = run.channels, L = run.frames, B = run.batch;
    const d = makeDiffusion(m.diffusion);
    const states: Float32Array[] = [], x0s: Float32Array[] = [];
    // Record the net's input (the state after each step) and output; stop after 4 calls.
    const ctl = new AbortController();
    const spy: Net = async (x, t, b, c, l) => {
      states.push(x.slice());
      if (states.length === 4) { ctl.abort(); return new Float32Array(x.length); }
      const y = await net(x, t, b, c, l);
      x0s.push(y.slice());
      return y;
    };
    await expect(sample(spy, d, C, { batch: B, frames: L, steps: 0, mode: 'ancestral', seed: run.seed, signal: ctl.signal }))
      .rejects.toMatchObject({ name: 'AbortError' });
    for (const s of run.ancestral_first_steps) {
      expect(s.t).toBe(1000 - s.k);
      expectClose(x0s[s.k - 1], flat(s.x0), 1e-4, `ancestral step ${s.k} x0`);
      expectClose(states[s.k], flat(s.x_next), 1e-4, `ancestral step ${s.k} x_next`);
    }
  });
});

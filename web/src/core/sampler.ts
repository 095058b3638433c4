/**
 * The sampling loop of shared/DIFFUSION.md: from seeded noise to a clean motion in normalized
 * feature space, (B, C, L) float32 C-order, with the network behind an async function so the
 * same loop runs with onnxruntime-web in a Web Worker and with a stub in tests.
 *
 * Noise: sample b of user seed S uses seed_b = sampleSeed(S, b); draw k = 0 is the start (x_T,
 * or the q_sample noise of an SDEdit start), draw k = 1, 2, ... the noise of the k-th step taken.
 * Buffers are allocated once per call; a step allocates nothing but the net's own output.
 */
import { ddim_sigma, ddim_step, p_sample, q_sample, respaced_timesteps, type Diffusion } from './diffusion';
import type { Manifest } from './manifest';
import { inpaint_x0, start_clean, start_mask, type Known } from './inpaint';
import { blend_joins } from './joins';
import { fillNoise, sampleSeed } from './rng';
import { dpmpp2m_step, solver_timesteps } from './solver';

/** The samplers: the few-step solver (core/solver.ts), respaced DDIM (the reference), the distilled
 *  student (respaced DDIM, eta 0, over the steps its network was trained for: the page runs it with
 *  the model's student network, manifest model.student), all T ancestral steps. */
export type SamplerMode = 'dpmpp2m' | 'ddim' | 'distilled' | 'ancestral';
export const SAMPLER_MODES: readonly SamplerMode[] = ['dpmpp2m', 'ddim', 'distilled', 'ancestral'];

/**
 * x0 = net(x_t, t): x (B, C, L) normalized features, t (B) float32 step indices; returns (B, C, L).
 * x and t are the sampler's own buffers, rewritten after the promise settles: read or copy them,
 * never keep or transfer them.
 */
export type Net = (x: Float32Array, t: Float32Array, B: number, C: number, L: number) => Promise<Float32Array>;

export interface SampleOptions {
  /** B, motions generated together. */
  batch: number;
  /** L, frames per motion. */
  frames: number;
  /** K respaced steps for 'ddim' and 'distilled', K network calls for 'dpmpp2m'; ignored for 'ancestral' (all T steps). */
  steps: number;
  mode: SamplerMode;
  /** DDIM stochasticity, default 0 (deterministic); 'dpmpp2m' and 'distilled' are deterministic and ignore it. */
  eta?: number;
  /** User seed, a 32-bit unsigned integer. */
  seed: number;
  /** SDEdit: the timestep t0 (0..T-1) to start at from a noised startX0; default: T - 1 from pure noise. */
  startStep?: number;
  /** SDEdit start: normalized clip features (B, C, L). Required when startStep is given. */
  startX0?: Float32Array;
  /** Inpainting (shared/DIFFUSION.md "Conditioning by inpainting"): known values and mask, both
   *  (B, C, L); after every network call x0 = mask * x_known + (1 - mask) * x0 (joins blended:
   *  joinWidth), and an SDEdit start starts from start_clean(startX0, known) (x_known, else the
   *  guide, else startX0). The network calls are the same as without it. */
  known?: Known;
  /** With `known`: the join width W (joins.ts join_width, manifest model.receptive_field - 1); every
   *  replaced x0 gets its joins blended over W frames (blend_joins) before the step uses it, so that
   *  the next call sees a motion that continues its kept runs, and an SDEdit start's clean motion
   *  against the mask and the guide together (start_mask). 0 or absent: not blended. */
  joinWidth?: number;
  /** Called after every step with (steps done, steps in all). */
  onStep?: (done: number, total: number) => void;
  /** Aborting stops the loop before the next step: sample() then rejects with an AbortError. */
  signal?: AbortSignal;
}

/** The timesteps visited (one network call each), highest first: all of T-1..0, or the respaced
 *  entries from t0 down when set, or the solver's grid from t0 (or T - 1) down to 0. */
export function sampleTimesteps(diff: Diffusion, opts: Pick<SampleOptions, 'steps' | 'mode' | 'startStep'>): number[] {
  const T = diff.T, t0 = opts.startStep;
  if (t0 !== undefined && !(Number.isInteger(t0) && t0 >= 0 && t0 < T)) throw new Error(`startStep is ${t0}, expected a whole number from 0 to ${T - 1}`);
  if (opts.mode === 'dpmpp2m') return solver_timesteps(T, opts.steps, t0);
  let ts: number[];
  if (opts.mode === 'ancestral') ts = Array.from({ length: T }, (_, i) => T - 1 - i);
  else if (opts.mode === 'ddim' || opts.mode === 'distilled') ts = respaced_timesteps(T, opts.steps).reverse();
  else throw new Error(`mode is ${JSON.stringify(opts.mode)}, expected one of ${SAMPLER_MODES.map((m) => `"${m}"`).join(', ')}`);
  return t0 === undefined ? ts : [t0, ...ts.filter((t) => t < t0)];
}

/**
 * The model's default sampler and step count: manifest sampling.sampler and sampling.steps
 * (calibrated by trainer/learn/calibrate_steps.py), 'ddim' and 50 without them; a sampler other
 * than the model's gets 50 steps, 'distilled' its student's (trainer/learn/sample.py default_sampler).
 */
export function defaultSampler(m: Pick<Manifest, 'sampling'> & { model?: Pick<Manifest['model'], 'student'> }, mode?: SamplerMode): { mode: SamplerMode; steps: number } {
  const own = m.sampling?.sampler ?? 'ddim', chosen = mode ?? own;
  const student = m.model?.student;
  if (chosen === 'distilled' && student) return { mode: chosen, steps: student.steps }; // the only count it was trained for
  const solver = m.sampling?.solver; // a distilled folder's calibrated count on its own network
  return { mode: chosen, steps: chosen === own ? (m.sampling?.steps ?? 50) : chosen === solver?.sampler ? solver.steps : 50 };
}

function abortError(): Error {
  return new DOMException('sampling was cancelled', 'AbortError');
}

/** Generate `batch` motions; returns the normalized x0 (B, C, L). */
export async function sample(net: Net, diff: Diffusion, C: number, opts: SampleOptions): Promise<Float32Array> {
  const B = opts.batch, L = opts.frames, eta = opts.mode === 'distilled' ? 0 : opts.eta ?? 0;
  if (!(Number.isInteger(B) && B >= 1)) throw new Error(`batch is ${B}, expected a whole number >= 1`);
  if (!(Number.isInteger(L) && L >= 1)) throw new Error(`frames is ${L}, expected a whole number >= 1`);
  if (!(eta >= 0)) throw new Error(`eta is ${eta}, expected a number >= 0`);
  const ts = sampleTimesteps(diff, opts);
  const size = C * L, n = B * size;
  const seeds = Array.from({ length: B }, (_, b) => sampleSeed(opts.seed >>> 0, b));
  const x = new Float32Array(n), noise = new Float32Array(n), tArr = new Float32Array(B);
  const prevX0 = opts.mode === 'dpmpp2m' ? new Float32Array(n) : null; // the solver's previous x0
  const known = opts.known;
  if (known && (known.x_known.length !== n || known.mask.length !== n)) {
    throw new Error(`known has x_known of ${known.x_known.length} and mask of ${known.mask.length} values, expected B * C * L = ${n}`);
  }
  const fixed = known ? new Float32Array(n) : null; // the net's x0 with the known values put in (and its joins blended)
  const W = opts.joinWidth ?? 0;
  const views = seeds.map((_, b) => noise.subarray(b * size, (b + 1) * size));
  const fill = (k: number) => {
    for (let b = 0; b < B; b++) fillNoise(views[b], seeds[b], k, C, L);
  };
  fill(0);
  if (opts.startStep !== undefined) {
    if (!opts.startX0 || opts.startX0.length !== n) {
      throw new Error(`startX0 has ${opts.startX0?.length ?? 0} values, expected B * C * L = ${n} for an SDEdit start`);
    }
    q_sample(diff, known ? blend_joins(start_clean(opts.startX0, known), start_mask(known), L, W) : opts.startX0, ts[0], noise, x);
  } else {
    x.set(noise);
  }
  const total = ts.length;
  for (let s = 0; s < total; s++) {
    if (opts.signal?.aborted) throw abortError();
    const t = ts[s];
    tArr.fill(t);
    const out = await net(x, tArr, B, C, L);
    if (opts.signal?.aborted) throw abortError();
    if (out.length !== n) throw new Error(`the network returned ${out.length} values, expected B * C * L = ${n}`);
    const x0 = known ? blend_joins(inpaint_x0(out, known, fixed!), known.mask, L, W) : out;
    const k = s + 1; // draw k is the noise of the k-th step
    if (opts.mode === 'ancestral') {
      if (t > 0) fill(k);
      p_sample(diff, x, x0, t, noise, x);
    } else if (prevX0) {
      if (s + 1 === total) x.set(x0); // the last call's x0 is the result
      else {
        const second = s > 0 && s + 2 < total; // first order on the first step and into the last timestep
        dpmpp2m_step(diff, x, x0, second ? prevX0 : null, s > 0 ? ts[s - 1] : -1, t, ts[s + 1], x);
        prevX0.set(x0); // copied: a wrapped net (loopNet) reuses its output array
      }
    } else {
      const tPrev = s + 1 < total ? ts[s + 1] : -1;
      if (ddim_sigma(diff, t, tPrev, eta) !== 0) fill(k);
      ddim_step(diff, x, x0, t, tPrev, eta, noise, x);
    }
    opts.onStep?.(s + 1, total);
  }
  // The fixed values come back exactly (ancestral's last mean is x0 up to rounding of its coefficients).
  return known ? inpaint_x0(x, known) : x;
}

/** x = z * std + mean per channel: (B, C, L) normalized float32 -> (B, C, L) float64 feature values. */
export function denormalize(m: Manifest, z: Float32Array, B: number, L: number): Float64Array {
  const C = m.features.num_channels, { mean, std } = m.normalization;
  if (z.length !== B * C * L) throw new Error(`denormalize: ${z.length} values, expected B * C * L = ${B} * ${C} * ${L}`);
  const out = new Float64Array(z.length);
  for (let b = 0; b < B; b++) {
    for (let c = 0; c < C; c++) {
      const o = (b * C + c) * L, s = std[c], mu = mean[c];
      for (let i = 0; i < L; i++) out[o + i] = z[o + i] * s + mu;
    }
  }
  return out;
}

/** z = (x - mean) / std per channel: (B, C, L) feature values -> normalized float32. */
export function normalize(m: Manifest, x: ArrayLike<number>, B: number, L: number, out?: Float32Array): Float32Array {
  const C = m.features.num_channels, { mean, std } = m.normalization;
  if (x.length !== B * C * L) throw new Error(`normalize: ${x.length} values, expected B * C * L = ${B} * ${C} * ${L}`);
  const z = out ?? new Float32Array(x.length);
  for (let b = 0; b < B; b++) {
    for (let c = 0; c < C; c++) {
      const o = (b * C + c) * L, s = std[c], mu = mean[c];
      for (let i = 0; i < L; i++) z[o + i] = (x[o + i] - mu) / s;
    }
  }
  return z;
}

/** Minimal slice of onnxruntime-web the adapter needs (so core does not import the runtime). */
export interface OrtLike {
  Tensor: new (type: 'float32', data: Float32Array, dims: readonly number[]) => unknown;
}
export interface OrtSessionLike {
  run(feeds: Record<string, unknown>): Promise<Record<string, unknown>>;
}

/**
 * A Net backed by an onnxruntime-web InferenceSession, feeding the inputs and reading the output
 * the manifest names. Pass the imported `ort` module: `ortNet(ort, session, manifest)`.
 */
export function ortNet(ort: OrtLike, session: OrtSessionLike, m: Manifest): Net {
  const [xName, tName] = m.model.inputs.map((i) => i.name);
  const outName = m.model.outputs[0].name;
  return async (x, t, B, C, L) => {
    const feeds = { [xName]: new ort.Tensor('float32', x, [B, C, L]), [tName]: new ort.Tensor('float32', t, [B]) };
    const res = await session.run(feeds);
    const y = res[outName] as { data: unknown } | undefined;
    if (!y || !(y.data instanceof Float32Array)) throw new Error(`the model gave no float32 output named ${JSON.stringify(outName)}`);
    return y.data;
  };
}

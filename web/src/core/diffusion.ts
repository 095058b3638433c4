/**
 * The diffusion schedule and single denoising steps, exactly as shared/DIFFUSION.md defines them
 * (the same names as trainer/learn/diffusion.py). Schedule arrays are Float64Array of length T; t = 0
 * is the least noisy step. Step functions work elementwise on flat Float32Arrays of any shape,
 * e.g. (B, C, L) normalized features, and write into `out` (which may be `xt` itself) so a
 * sampling loop allocates nothing per step.
 */
import type { Manifest } from './manifest';

export interface Diffusion {
  T: number;
  betas: Float64Array;
  alphas_cumprod: Float64Array;
  alphas_cumprod_prev: Float64Array;
  posterior_mean_coef1: Float64Array;
  posterior_mean_coef2: Float64Array;
  posterior_variance: Float64Array;
  posterior_log_variance_clipped: Float64Array;
}

/** numpy.linspace(start, stop, n): start + i * step, the last entry exactly `stop`. */
function linspace(start: number, stop: number, n: number): Float64Array {
  const out = new Float64Array(n);
  const step = n > 1 ? (stop - start) / (n - 1) : 0;
  for (let i = 0; i < n; i++) out[i] = start + i * step;
  if (n > 1) out[n - 1] = stop;
  return out;
}

/** The betas of manifest.diffusion: cosine (Nichol and Dhariwal 2021) or linear. */
export function makeBetas(d: Manifest['diffusion']): Float64Array {
  const T = d.timesteps;
  if (!(Number.isInteger(T) && T >= 1)) throw new Error(`diffusion/timesteps: is ${T}, expected a whole number >= 1`);
  if (d.schedule === 'linear') return linspace(d.beta_start ?? 0.1 / T, d.beta_end ?? 20 / T, T);
  if (d.schedule !== 'cosine') throw new Error(`diffusion/schedule: is ${JSON.stringify(d.schedule)}, expected "cosine" or "linear"`);
  const s = d.cosine_s ?? 0.008, maxBeta = d.max_beta ?? 0.999;
  const f = (u: number) => Math.cos(((u + s) / (1 + s)) * Math.PI / 2) ** 2;
  const betas = new Float64Array(T);
  for (let i = 0; i < T; i++) betas[i] = Math.min(1 - f((i + 1) / T) / f(i / T), maxBeta);
  return betas;
}

/** Every schedule array of DIFFUSION.md "Schedule". */
export function makeDiffusion(d: Manifest['diffusion']): Diffusion {
  const betas = makeBetas(d);
  const T = betas.length;
  const ac = new Float64Array(T), acPrev = new Float64Array(T);
  const c1 = new Float64Array(T), c2 = new Float64Array(T), pv = new Float64Array(T), plv = new Float64Array(T);
  let prod = 1;
  for (let t = 0; t < T; t++) {
    acPrev[t] = prod;
    prod *= 1 - betas[t];
    ac[t] = prod;
  }
  for (let t = 0; t < T; t++) {
    pv[t] = betas[t] * (1 - acPrev[t]) / (1 - ac[t]);
    c1[t] = betas[t] * Math.sqrt(acPrev[t]) / (1 - ac[t]);
    c2[t] = (1 - acPrev[t]) * Math.sqrt(1 - betas[t]) / (1 - ac[t]);
  }
  // Clipped: the variance at t = 0 is 0, so its log takes the value of t = 1.
  for (let t = 0; t < T; t++) plv[t] = Math.log(t === 0 && T > 1 ? pv[1] : pv[t]);
  return {
    T, betas, alphas_cumprod: ac, alphas_cumprod_prev: acPrev, posterior_mean_coef1: c1,
    posterior_mean_coef2: c2, posterior_variance: pv, posterior_log_variance_clipped: plv,
  };
}

/** K steps spread over 0..T-1: round(k (T - 1) / (K - 1)) for k = 0..K-1, halves rounded up as
 * trainer/learn/diffusion.py does (floor(v + 0.5)); K = 1: [T - 1]. */
export function respaced_timesteps(T: number, K: number): number[] {
  if (!(Number.isInteger(K) && K >= 1 && K <= T)) throw new Error(`steps: is ${K}, expected a whole number from 1 to T = ${T}`);
  if (K === 1) return [T - 1];
  const out: number[] = [];
  for (let k = 0; k < K; k++) out.push(Math.floor((k * (T - 1)) / (K - 1) + 0.5));
  return out;
}

function check(n: number, ...arrays: ArrayLike<number>[]): void {
  for (const a of arrays) if (a.length < n) throw new Error(`diffusion step: an array has ${a.length} elements, expected ${n}`);
}

function checkT(diff: Diffusion, t: number): void {
  if (!(Number.isInteger(t) && t >= 0 && t < diff.T)) throw new Error(`timestep t is ${t}, expected a whole number from 0 to ${diff.T - 1}`);
}

/** x_t = sqrt(ab[t]) x0 + sqrt(1 - ab[t]) noise. */
export function q_sample(diff: Diffusion, x0: Float32Array, t: number, noise: Float32Array, out?: Float32Array): Float32Array {
  checkT(diff, t);
  const n = x0.length, o = out ?? new Float32Array(n);
  check(n, noise, o);
  const a = Math.sqrt(diff.alphas_cumprod[t]), b = Math.sqrt(1 - diff.alphas_cumprod[t]);
  for (let i = 0; i < n; i++) o[i] = a * x0[i] + b * noise[i];
  return o;
}

/** One ancestral step t -> t-1 given the net's x0: posterior mean, plus noise when t > 0. */
export function p_sample(diff: Diffusion, xt: Float32Array, x0: Float32Array, t: number, noise: Float32Array, out?: Float32Array): Float32Array {
  checkT(diff, t);
  const n = xt.length, o = out ?? new Float32Array(n);
  check(n, x0, o);
  const c1 = diff.posterior_mean_coef1[t], c2 = diff.posterior_mean_coef2[t];
  if (t > 0) {
    check(n, noise);
    const sd = Math.exp(0.5 * diff.posterior_log_variance_clipped[t]);
    for (let i = 0; i < n; i++) o[i] = c1 * x0[i] + c2 * xt[i] + sd * noise[i];
  } else {
    for (let i = 0; i < n; i++) o[i] = c1 * x0[i] + c2 * xt[i];
  }
  return o;
}

/** sigma of a respaced step t -> tPrev (-1: none) for a given eta. */
export function ddim_sigma(diff: Diffusion, t: number, tPrev: number, eta: number): number {
  const ab = diff.alphas_cumprod[t], abPrev = tPrev < 0 ? 1 : diff.alphas_cumprod[tPrev];
  return eta * Math.sqrt((1 - abPrev) / (1 - ab)) * Math.sqrt(1 - ab / abPrev);
}

/**
 * One respaced (DDIM) step from t to tPrev (-1: none, the last step) given the net's x0. With
 * sigma = 0 (eta = 0 or the last step) `noise` is not read and may be empty.
 */
export function ddim_step(diff: Diffusion, xt: Float32Array, x0: Float32Array, t: number, tPrev: number, eta: number, noise: Float32Array, out?: Float32Array): Float32Array {
  checkT(diff, t);
  if (tPrev >= 0) checkT(diff, tPrev);
  const n = xt.length, o = out ?? new Float32Array(n);
  check(n, x0, o);
  const ab = diff.alphas_cumprod[t], abPrev = tPrev < 0 ? 1 : diff.alphas_cumprod[tPrev];
  const sigma = ddim_sigma(diff, t, tPrev, eta);
  const sab = Math.sqrt(ab), inv = 1 / Math.sqrt(1 - ab);
  const a = Math.sqrt(abPrev), b = Math.sqrt(Math.max(0, 1 - abPrev - sigma * sigma));
  if (sigma !== 0) {
    check(n, noise);
    for (let i = 0; i < n; i++) {
      const eps = (xt[i] - sab * x0[i]) * inv;
      o[i] = a * x0[i] + b * eps + sigma * noise[i];
    }
  } else {
    for (let i = 0; i < n; i++) {
      const eps = (xt[i] - sab * x0[i]) * inv;
      o[i] = a * x0[i] + b * eps;
    }
  }
  return o;
}

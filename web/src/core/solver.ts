/**
 * DPM-Solver++(2M), the few-step sampler of shared/DIFFUSION.md "DPM-Solver++(2M)" (the same names
 * as trainer/learn/solvers.py): the probability-flow ODE of the x0-predicting network solved in
 * data-prediction form, multistep second order, on the half log-SNR lambda_t = log(alpha_t / sigma_t).
 * Each visited timestep is one network call, so `steps` = network calls, also from an SDEdit
 * start (the grid runs from the start step down to 0). The first step and the step into the last
 * timestep are first order (DDIM's): the last interval reaches lambda(0), far longer than the one
 * before, where the second order's extrapolation would amplify the error. Deterministic: the only
 * noise is draw 0.
 * Step functions work elementwise on flat Float32Arrays of (B, C, L) and may write into `xt`.
 */
import type { Diffusion } from './diffusion';

/** lambda_t = log(alpha_t / sigma_t) = 0.5 log(ab / (1 - ab)); falls as t rises. */
export function half_log_snr(diff: Diffusion, t: number): number {
  const ab = diff.alphas_cumprod[t];
  return 0.5 * (Math.log(ab) - Math.log1p(-ab));
}

/**
 * The timesteps DPM-Solver++(2M) visits, highest first: K = min(steps, tStart + 1) whole numbers
 * spread evenly from tStart (default T - 1) down to 0, t_k = floor(tStart (K - 1 - k) / (K - 1) + 0.5)
 * for k = 0..K-1 (K = 1: [tStart]).
 */
export function solver_timesteps(T: number, steps: number, tStart?: number): number[] {
  const top = tStart ?? T - 1;
  if (!(Number.isInteger(top) && top >= 0 && top <= T - 1)) throw new Error(`startStep is ${top}, expected a whole number from 0 to ${T - 1}`);
  if (!(Number.isInteger(steps) && steps >= 1 && steps <= T)) throw new Error(`steps: is ${steps}, expected a whole number from 1 to T = ${T}`);
  const K = Math.min(steps, top + 1);
  if (K === 1) return [top];
  const ts: number[] = [];
  for (let k = 0; k < K; k++) ts.push(Math.floor((top * (K - 1 - k)) / (K - 1) + 0.5));
  return ts;
}

/**
 * One DPM-Solver++(2M) step from t to tNext < t given the net's x0 at t and the x0 of the call
 * before at tBefore > t (prevX0 null on the first step, which is then DDIM's step):
 * x' = (sigma' / sigma) x - alpha' expm1(-h) D, h = lambda(tNext) - lambda(t), D = x0, or
 * D = (1 + 1 / (2 r)) x0 - prevX0 / (2 r), r = (lambda(t) - lambda(tBefore)) / h.
 */
export function dpmpp2m_step(diff: Diffusion, xt: Float32Array, x0: Float32Array, prevX0: Float32Array | null,
  tBefore: number, t: number, tNext: number, out?: Float32Array): Float32Array {
  const n = xt.length, o = out ?? new Float32Array(n);
  if (x0.length < n || o.length < n || (prevX0 && prevX0.length < n)) throw new Error(`dpmpp2m_step: an array has fewer than ${n} elements`);
  if (!(tNext >= 0 && tNext < t && t < diff.T)) throw new Error(`dpmpp2m_step: steps ${t} -> ${tNext}, expected 0 <= tNext < t < ${diff.T}`);
  const lam = half_log_snr(diff, t), h = half_log_snr(diff, tNext) - lam;
  const ab = diff.alphas_cumprod[t], abNext = diff.alphas_cumprod[tNext];
  const a = Math.sqrt((1 - abNext) / (1 - ab)), b = -Math.sqrt(abNext) * Math.expm1(-h);
  if (!prevX0) {
    for (let i = 0; i < n; i++) o[i] = a * xt[i] + b * x0[i];
    return o;
  }
  const r = (lam - half_log_snr(diff, tBefore)) / h, c0 = 1 + 0.5 / r, c1 = 0.5 / r;
  for (let i = 0; i < n; i++) o[i] = a * xt[i] + b * (c0 * x0[i] - c1 * prevX0[i]);
  return o;
}

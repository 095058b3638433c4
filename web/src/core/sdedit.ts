/**
 * Variety, and the crowd's "closeness to the original" = 1 - variety (SDEdit, shared/DIFFUSION.md
 * "SDEdit start"; trainer/learn/sdedit.py is the Python twin): instead of pure
 * noise, start from the training clip noised to step t0 and denoise from there. Closeness 0 is
 * "fully new" (the usual start from x_T, no clip involved); closeness 1 is "almost the original"
 * (t0 = 1% of T: only a little noise, so the result stays close to the clip). In between t0
 * falls linearly with the closeness.
 *
 * The clip (manifest.clip.features: normalized (C, clip_frames) float32, C-order) is cut to the
 * agent's length from a seeded offset, wrapping around to its start when the agent is longer.
 */
import { mix32, uniform } from './rng';

/** The SDEdit start step for a variety in [0, 1] (1 - closeness), or undefined for variety 1 (pure
 *  noise): from 1 % of T at variety 0 up to T - 1, linearly (trainer/learn/sdedit.py variety_step). */
export function varietyStep(variety: number, T: number): number | undefined {
  if (!(variety >= 0 && variety <= 1)) throw new Error(`variety is ${variety}, expected a number from 0 to 1`);
  if (variety === 1) return undefined;
  const tMin = Math.max(1, Math.round(0.01 * T));
  return Math.round(tMin + (T - 1 - tMin) * variety);
}

/** The SDEdit start step for a closeness in [0, 1], or undefined for closeness 0 (pure noise). */
export function closenessStep(closeness: number, T: number): number | undefined {
  if (!(closeness >= 0 && closeness <= 1)) throw new Error(`closeness is ${closeness}, expected a number from 0 to 1`);
  return varietyStep(1 - closeness, T);
}

/** Where an agent's clip window starts: a frame 0..clipFrames-1 drawn from the agent's sample seed. */
export function clipOffset(agentSeed: number, clipFrames: number): number {
  return Math.floor(uniform(mix32((agentSeed ^ 0x5bd1e995) >>> 0), 0) * clipFrames);
}

/**
 * Frames offset .. offset + L - 1 of the clip z (C, clipFrames), wrapping past its end, as
 * (C, L) written into out at outOffset (out may hold a whole batch (B, C, L)).
 */
export function clipWindow(z: Float32Array, C: number, clipFrames: number, L: number, offset: number,
  out: Float32Array = new Float32Array(C * L), outOffset = 0): Float32Array {
  if (z.length !== C * clipFrames) throw new Error(`clip features have ${z.length} values, expected C * clip_frames = ${C} * ${clipFrames}`);
  if (out.length < outOffset + C * L) throw new Error(`clipWindow: out has ${out.length} values, needs ${outOffset + C * L}`);
  for (let c = 0; c < C; c++) {
    const src = c * clipFrames, dst = outOffset + c * L;
    for (let i = 0; i < L; i++) out[dst + i] = z[src + ((offset + i) % clipFrames)];
  }
  return out;
}

/**
 * The single view's generation settings: the form's fields read and checked against the model
 * (each bad field one sentence), the size cap, and the variety's SDEdit start (trainer/learn/sdedit.py
 * rules, so variation b of a seed is the same motion as `trainer sample --variety`).
 */
import { MAX_VALUES, clipOffset, clipWindow, sampleSeed, varietyStep } from '../../core/index';
import type { Manifest } from '../../core/index';
import { ModelFileError } from '../../runtime/models';
import type { GenerateParams } from '../../runtime/protocol';
import { $, readNumber } from '../../view/ui';

/** The SDEdit start of a request: every variation's clip window (B, C, L) from its seeded offset. */
export function varietyStart(m: Manifest, clip: Float32Array, variety: number, seed: number, batch: number, frames: number):
Pick<GenerateParams, 'startStep' | 'startX0'> {
  const startStep = varietyStep(variety, m.diffusion.timesteps);
  if (startStep === undefined) return {};
  const C = m.features.num_channels, F = m.training.clip_frames, x0 = new Float32Array(batch * C * frames);
  for (let b = 0; b < batch; b++) clipWindow(clip, C, F, frames, clipOffset(sampleSeed(seed, b), F), x0, b * C * frames);
  return { startStep, startX0: x0 };
}

/** The generation form read against the model `m`; `clip`: its normalized clip features, which a
 *  variety below 1 starts from (null: the slider is off). `over`: an edit's own length (frames,
 *  instead of the Length field), seed and number of motions. Throws a ModelFileError listing every field that is not usable. */
export function readSettings(m: Manifest, clip: Float32Array | null, over: { frames?: number; seed?: number; batch?: number } = {}): GenerateParams {
  const problems: string[] = [];
  const get = (id: string, label: string, min: number, max: number, integer: boolean) => {
    const v = readNumber(id, label, min, max, integer);
    if (typeof v === 'string') { problems.push(v); return NaN; }
    return v;
  };
  const batch = over.batch ?? get('n-variations', 'Variations', 1, 64, true);
  const seconds = over.frames ? over.frames * m.frame_time : get('length', 'Length', m.model.min_frames * m.frame_time, 600, false);
  const mode = $<HTMLSelectElement>('mode').value as GenerateParams['mode'];
  const steps = mode === 'ancestral' ? m.diffusion.timesteps : get('steps', 'Steps', 1, m.diffusion.timesteps, true);
  const seed = over.seed ?? get('seed', 'Seed', 0, 2 ** 32 - 1, true);
  if (problems.length) throw new ModelFileError('', problems);
  const frames = over.frames ?? Math.max(m.model.min_frames, Math.round(seconds / m.frame_time));
  const values = batch * frames * m.features.num_channels;
  if (values > MAX_VALUES) {
    const most = Math.floor(MAX_VALUES / (frames * m.features.num_channels));
    throw new ModelFileError('', [
      `${batch} variations x ${frames} frames x ${m.features.num_channels} channels = ${(values / 1e6).toFixed(1)} million values per step, ` +
      `more than the ${MAX_VALUES / 1e6} million this page works with: ask for at most ${most} variations of this length, or shorter ones`]);
  }
  const loop = $<HTMLInputElement>('seamless').checked;
  const variety = Number($<HTMLInputElement>('variety').value) / 100;
  const start = clip && variety < 1 ? varietyStart(m, clip, variety, seed, batch, frames) : {};
  return { batch, frames, steps, mode, eta: m.sampling?.eta ?? 0, seed, loop, ...start };
}

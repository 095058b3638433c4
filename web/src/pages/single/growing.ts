/**
 * Endless playback's side in the single view (./endless.ts asks, this answers): one chunk
 * generated with the page's settings, and the variations grown by the chunks' frames, each
 * decoded again whole and locked.
 */
import { decode, denormalize } from '../../core/index';
import type { Known } from '../../core/index';
import { Cancelled, type Engine } from '../../runtime/engine';
import { ModelFileError } from '../../runtime/models';
import type { GenerateParams, PoseData } from '../../runtime/protocol';
import { rigPositions } from '../../view/rig';
import { lock, type Loaded, type Variation } from './motions';
import { readSettings } from './settings';

/** One chunk of endless playback (./endless.ts): the generation settings at the chunk's length,
 *  seed + chunk, never a loop; null when the variations were replaced meanwhile (`generation`,
 *  the page's count of generations, moved on) or it was cancelled. */
export async function endlessChunk(engine: Engine, model: Loaded | null, variations: Variation[], generation: () => number,
  known: Known, frames: number, chunk: number): Promise<Float32Array[] | null> {
  const v = variations[0];
  if (!model || !v) return null;
  const my = generation();
  const over = { frames, seed: (v.seed + chunk) >>> 0, batch: variations.length, takes: 1 }; // a continuation draws one take
  let settings: GenerateParams;
  try {
    settings = readSettings(model.manifest, model.clipFeatures, over);
  } catch (e) {
    throw new Error(e instanceof ModelFileError ? e.problems.join('; ') : String(e)); // a field the user changed since
  }
  const params = { ...settings, loop: false, known };
  try {
    const { poses } = await engine.generate(params);
    return my === generation() ? poses.map((q) => q.features!) : null;
  } catch (e) {
    if (e instanceof Cancelled) return null;
    throw e;
  }
}

/** Endless playback appended frames: every variation decoded again whole (its features now
 *  `frames` long) and locked, shown locked while `lockFeet`. */
export function growVariations(model: Loaded, variations: Variation[], features: Float32Array[], frames: number, lockFeet: boolean): void {
  const m = model.manifest, C = m.features.num_channels;
  variations.forEach((v, b) => {
    const old = v.pose.frames, mask = v.mask && new Float32Array(C * frames);
    if (mask && v.mask) for (let c = 0; c < C; c++) mask.set(v.mask.subarray(c * old, (c + 1) * old), c * frames);
    const raw: PoseData = { ...decode(m, denormalize(m, features[b], 1, frames), frames, v.start ?? undefined), cycle: null, features: features[b] };
    const locked = lock(model, raw, mask).pose;
    Object.assign(v, { raw, locked, pose: lockFeet ? locked : raw, features: features[b], mask, seconds: frames * m.frame_time });
    v.actor.positions = rigPositions(model.rig, v.pose);
    v.actor.frames = frames;
  });
}

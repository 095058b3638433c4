/**
 * The single view's generation settings: the form's fields read and checked against the model
 * (each bad field one sentence), the size cap, and the variety's SDEdit start (trainer/learn/sdedit.py
 * rules, so variation b of a seed is the same motion as `trainer sample --variety`); the form set
 * to a model's defaults, the Variety slider's text; the runtime's settings from the page URL.
 */
import { MAX_TAKES, MAX_VALUES, clipOffset, clipWindow, clip_travel, defaultSampler, sampleSeed, smoothing_for, take_seed, varietyMeasured, varietyStep } from '../../core/index';
import type { Manifest } from '../../core/index';
import { ModelFileError } from '../../runtime/models';
import type { GenerateParams, GenerateTimings } from '../../runtime/protocol';
import { $, readNumber } from '../../view/ui';
import type { Loaded } from './motions';

/** ONNX Runtime WASM threads: ?threads=N in the page URL, else one per core but one (left to the
 *  page and the browser), up to 4. On 2 cores 1 thread samples faster than 2 (docs/benchmarks.md). */
export function wasmThreads(): number {
  const asked = Number(new URLSearchParams(location.search).get('threads'));
  if (Number.isInteger(asked) && asked >= 1) return Math.min(asked, 16);
  return Math.max(1, Math.min((navigator.hardwareConcurrency || 1) - 1, 4));
}

/** Warm-up budget after loading, ms: ?warmup_ms=N in the page URL, else 1500. */
export function warmupMs(): number {
  const asked = Number(new URLSearchParams(location.search).get('warmup_ms') ?? 1500);
  return Number.isFinite(asked) && asked >= 0 ? asked : 1500;
}

/** The SDEdit start of a request: every take's every variation's clip window (takes, B, C, L), take j's
 *  from the offsets of seed take_seed(seed, j) (core/takes.ts), as `trainer sample` draws them. */
export function varietyStart(m: Manifest, clip: Float32Array, variety: number, seed: number, batch: number, frames: number,
  takes = 1): Pick<GenerateParams, 'startStep' | 'startX0'> {
  const startStep = varietyStep(variety, m.diffusion.timesteps);
  if (startStep === undefined) return {};
  const C = m.features.num_channels, F = m.training.clip_frames, x0 = new Float32Array(takes * batch * C * frames);
  for (let j = 0; j < takes; j++) {
    const s = take_seed(seed, j);
    for (let b = 0; b < batch; b++) clipWindow(clip, C, F, frames, clipOffset(sampleSeed(s, b), F), x0, (j * batch + b) * C * frames);
  }
  return { startStep, startX0: x0 };
}

/** The generation form read against the model `m`; `clip`: its normalized clip features, which a
 *  variety below 1 starts from (null: the slider is off). `over`: an edit's own length (frames,
 *  instead of the Length field), seed, number of motions and takes (an edit draws one). Throws a
 *  ModelFileError listing every field that is not usable. */
export function readSettings(m: Manifest, clip: Float32Array | null,
  over: { frames?: number; seed?: number; batch?: number; takes?: number } = {}): GenerateParams {
  const problems: string[] = [];
  const get = (id: string, label: string, min: number, max: number, integer: boolean) => {
    const v = readNumber(id, label, min, max, integer);
    if (typeof v === 'string') { problems.push(v); return NaN; }
    return v;
  };
  const batch = over.batch ?? get('n-variations', 'Variations', 1, 64, true);
  const seconds = over.frames ? over.frames * m.frame_time : get('length', 'Length', m.model.min_frames * m.frame_time, 600, false);
  const mode = $<HTMLSelectElement>('mode').value as GenerateParams['mode'];
  const steps = mode === 'ancestral' ? m.diffusion.timesteps
    : mode === 'distilled' && m.model.student ? m.model.student.steps // the student's own count
      : get('steps', 'Steps', 1, m.diffusion.timesteps, true);
  const seed = over.seed ?? get('seed', 'Seed', 0, 2 ** 32 - 1, true);
  const takesField = $<HTMLInputElement>('takes');
  const takes = over.takes ?? (takesField.disabled ? 1 : get('takes', 'Takes', 1, MAX_TAKES, true));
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
  const start = clip && variety < 1 ? varietyStart(m, clip, variety, seed, batch, frames, takes) : {};
  const smoothing = smoothing_for(m.sampling, clip ? variety : 1); // the sigma calibrated for this variety
  return { batch, frames, steps, mode, eta: m.sampling?.eta ?? 0, seed, loop, smoothing, takes, ...start };
}

/** What the takes did, for the info line: "" for one take. */
export function takesSummary(t: Pick<GenerateTimings, 'takes' | 'coverage'>): string {
  if (t.takes <= 1) return '';
  const cov = t.coverage ? `: the kept takes show ${pct(t.coverage.kept)} of the clip's 1-s windows (all takes ${pct(t.coverage.all)})` : '';
  return `Best of ${t.takes} takes${cov}. `;
}

const pct = (x: number) => `${Math.round(100 * x)}%`;

/** The form set to the model's defaults: its calibrated sampler and steps and takes, the Path edit's
 *  radius and speed hint, the shortest Length. */
export function applyDefaults(model: Pick<Loaded, 'manifest' | 'rig' | 'clipFeatures' | 'clip'>): void {
  const m = model.manifest;
  // Takes (core/takes.ts): the model's sampling.takes, compared with the training clip; none without one.
  const takes = $<HTMLInputElement>('takes');
  takes.value = String(model.clip ? m.sampling?.takes ?? 1 : 1);
  takes.disabled = !model.clip;
  takes.title = model.clip ? TAKES_TITLE : 'This model folder has no training clip (clip.f32 or clip.bvh) to compare takes with';
  const { mode, steps } = defaultSampler(m); // the calibrated sampler and steps (trainer/learn/calibrate_steps.py, distill.py)
  // The distilled student is offered only by a model that has one; it runs the steps it was trained for.
  const distilled = $<HTMLSelectElement>('mode').querySelector<HTMLOptionElement>('option[value="distilled"]')!;
  distilled.hidden = distilled.disabled = !m.model.student;
  $<HTMLSelectElement>('mode').value = mode;
  $<HTMLInputElement>('steps').value = String(steps);
  $<HTMLInputElement>('steps').disabled = mode === 'distilled';
  $<HTMLInputElement>('steps').max = String(m.diffusion.timesteps);
  // The Path edit's defaults: a circle twice the skeleton's size, the clip's own speed shown.
  $<HTMLInputElement>('path-radius').value = String(Number((2 * model.rig.size).toPrecision(2)));
  const clip = model.clipFeatures;
  $<HTMLInputElement>('path-speed').placeholder = clip ? `clip's: ${(clip_travel(m, clip).perFrame / m.frame_time).toPrecision(3)}` : 'give one';
  const minSeconds = m.model.min_frames * m.frame_time;
  $<HTMLInputElement>('length').min = String(Math.ceil(minSeconds * 10) / 10);
}

const TAKES_TITLE = 'Each variation is drawn this many times and the take that shows most of the training clip is kept ' +
  '(the model\'s calibrated default; 1 = every first take, fastest)';

type VarietyModel = Pick<Loaded, 'manifest' | 'clipFeatures'> | null;

/** The Variety slider works only with the clip's features (clip.f32) to start from; it starts
 *  at the model's calibrated default (manifest sampling.variety, trainer/learn/calibrate_variety.py). */
export function setVarietyAvailable(model: VarietyModel, on: boolean): void {
  const v = $<HTMLInputElement>('variety');
  v.value = String(calibratedVariety(model) ?? 100);
  v.disabled = !on;
  v.title = on ? '' : 'This model folder has no clip.f32 (the training clip\'s features) to start from';
  showVariety(model);
}

export function showVariety(model: VarietyModel): void {
  const v = Number($<HTMLInputElement>('variety').value) / 100;
  const T = model?.manifest.diffusion.timesteps ?? 1000, t0 = varietyStep(v, T);
  $('variety-text').textContent = (t0 === undefined ? 'fully new (from noise)' : `from the clip noised to step ${t0} of ${T}`) +
    (Math.round(v * 100) === calibratedVariety(model) ? ' (this model\'s calibrated default)' : '') +
    measuredText(model, v);
}

/** What the model's variety calibration measured at this variety, for the line under the slider:
 *  "" where it did not try it. */
function measuredText(model: VarietyModel, v: number): string {
  const got = model?.clipFeatures ? varietyMeasured(model.manifest, v) : null;
  if (!got) return '';
  const feet = got.skate === null ? '' : `, their locked feet slide ${got.skate.toFixed(2)}x as fast as the clip's`;
  return `; measured after training: its samples show ${Math.round(100 * got.coverage)}% of the clip's 1-s windows${feet}`;
}

/** The model's calibrated variety in percent (manifest sampling.variety), or null when it has
 *  none or its folder has no clip features to start from (then the slider stays at 100). */
function calibratedVariety(m: VarietyModel): number | null {
  const variety = m?.manifest.sampling?.variety;
  return m?.clipFeatures && variety !== undefined ? Math.round(variety * 100) : null;
}

/**
 * The single view's controller: opens a model (bundled or dropped), runs generations in the worker
 * with a progress bar and Cancel, lists the motions (hide, solo, BVH download, download all as a
 * zip), and drives playback and the camera (frame all, preset views). The Edit panel (./edit.ts)
 * generates the same way with one inpainting request (in-between, extension, keyframes, body parts
 * picked on the skeleton, a path on the ground) and shows what it fixed; endless playback
 * (./endless.ts) keeps appending chunks to the variations.
 * Every user-fixable failure ends up in the page's error panel, never only in the console.
 */
import { FootLocker, ManifestError, clip_travel, decode, defaultSampler, denormalize, lockSummary, parseManifest, restore_fixed_rotations, tile_known, varietyStep, with_rotations } from '../../core/index';
import type { Known, LocalPose, Manifest, SamplerMode } from '../../core/index';
import { bvhFileName, bvhText, saveBytes, saveText, taggedName } from '../../export/download';
import { glbFileName, motionGlb } from '../../export/gltf';
import { zipFiles } from '../../export/zip';
import { Cancelled, Engine, EngineError } from '../../runtime/engine';
import { ModelFileError, TRAIN_HINT, fetchIndex, fetchModel, fillModelSelect, readDroppedFiles, type ModelFiles } from '../../runtime/models';
import type { GenerateParams, GenerateTimings, PoseData, RuntimeInfo } from '../../runtime/protocol';
import { Playback, type PlaybackSnapshot } from '../../view/playback';
import { makeRig, rigPositions, type Rig } from '../../view/rig';
import { $, bindFileDrop, clearError, formatSeconds, showError, typingIn } from '../../view/ui';
import { bindExportControls, exportOptions } from '../../view/exportControls';
import type { ViewName } from '../../view/stage';
import { Viewer, type Actor } from '../../view/viewer';
import { clipActor } from './clip';
import { EDIT_NAMES, fillSources, readEdit, showEditFields, type EditRequest, type EditSource } from './edit';
import { Endless } from './endless';
import { readSettings } from './settings';
import { onStageClick, pickJoint, subtreePoints } from '../../view/jointPick';
import { PathOverlay, toGround } from '../../view/pathDraw';
import { showFixedRanges } from '../../view/timelineMarks';


/** ONNX Runtime WASM threads: ?threads=N in the page URL, else one per core but one (left to the
 *  page and the browser), up to 4. On 2 cores 1 thread samples faster than 2 (docs/benchmarks.md). */
function wasmThreads(): number {
  const asked = Number(new URLSearchParams(location.search).get('threads'));
  if (Number.isInteger(asked) && asked >= 1) return Math.min(asked, 16);
  return Math.max(1, Math.min((navigator.hardwareConcurrency || 1) - 1, 4));
}

/** Warm-up budget after loading, ms: ?warmup_ms=N in the page URL, else 1500. */
function warmupMs(): number {
  const asked = Number(new URLSearchParams(location.search).get('warmup_ms') ?? 1500);
  return Number.isFinite(asked) && asked >= 0 ? asked : 1500;
}
const PALETTE = ['#5fb3ff', '#ff9f43', '#2ed573', '#ff6b81', '#a29bfe', '#feca57', '#48dbfb', '#ff7f50'];

interface Loaded {
  manifest: Manifest;
  rig: Rig;
  info: RuntimeInfo;
  clip: Actor | null;
  /** The normalized training clip (C, clip_frames) that a variety below 1 starts from, or null. */
  clipFeatures: Float32Array | null;
  /** "Lock feet": each variation locked once, against the training clip (shared/FOOTLOCK.md). */
  feet: FootLocker;
}

interface Variation {
  /** What is shown and downloaded: `locked` while "Lock feet" is on, else `raw`. */
  pose: PoseData;
  raw: PoseData;
  locked: PoseData;
  actor: Actor;
  seed: number;
  index: number;
  seconds: number;
  /** Normalized features (C, frames): what a later edit keeps pieces of, and endless playback extends. */
  features: Float32Array;
  /** The edit's mask (C, frames) of this motion (its fixed values), or null for a plain variation. */
  mask: Float32Array | null;
  /** The root's start state it was decoded from (a path's), or null: the origin, yaw 0. */
  start: { position: number[]; yaw: number } | null;
}

/** Everything a test or benchmark may read back (window.__herd). */
export interface AppState {
  status: 'starting' | 'loading' | 'ready' | 'generating' | 'error';
  model: string | null;
  info: RuntimeInfo | null;
  lastTimings: (GenerateTimings & { params: Omit<GenerateParams, 'startX0'>; wallMs: number }) | null;
  /** Steps done and in all of the running (or last) generation. */
  progress: { done: number; total: number };
  /** The last cancelled generation, as the worker saw it. */
  lastCancel: { requestedAt: number; stoppedAt: number; total: number } | null;
  /** Shown motions: the clip (when shown) first, then the variations; hidden ones stay listed. */
  shown: { label: string; frames: number; kind: 'clip' | 'variation'; file: string | null; visible: boolean }[];
  /** The files the last dropped or picked model was read from, and those ignored. */
  files: { used: string[]; ignored: string[] } | null;
  /** Playback now: time (s), frame (0-based) of frames, playing, loop, measured draws per second. */
  playback(): PlaybackSnapshot;
  /** [px, py, pz, tx, ty, tz]: camera position and orbit target, three.js world. */
  camera(): number[];
  /** (P * 3) normalized device coordinates of shown motion i at frame f, as on screen now. */
  screen(i: number, frame: number): number[];
  points: number;
  frameTime: number;
  /** (F * P * 3) positions of shown motion i, file units, as drawn (before layout shift). */
  positions(i: number): number[];
  /** (P * 3) positions of shown motion i at frame f as displayed: three.js world, Y up. */
  displayed(i: number, frame: number): number[];
  /** BVH text of variation i (0-based among variations) and its download file name. */
  bvh(i: number): { name: string; text: string };
  /** The edit the shown variations were made with, or null: what is fixed (output seconds), the
   *  fixed joints (body parts) and the path's ground points. */
  edit: { kind: string; frames: number; ranges: [number, number][]; joints: string[]; path: number[][] | null; speed: number | null; summary: string } | null;
  /** The labels of the motions an edit can keep pieces of (the Source select's options). */
  sources(): string[];
  /** Endless playback: running, chunks appended. */
  endless(): { on: boolean; chunks: number };
  /** The ground points (a, b) of the path drawn so far. */
  drawn(): number[][];
}

export class App {
  private viewer: Viewer;
  private engine = new Engine();
  private playback: Playback;
  private model: Loaded | null = null;
  private variations: Variation[] = [];
  /** Shown motions the user hid (by actor, so they stay hidden when the clip is toggled). */
  private hidden = new Set<Actor>();
  /** The edit the shown variations come from (null: plain variations). */
  private lastEdit: EditRequest | null = null;
  /** Joints picked on the skeleton for a Body parts edit. */
  private picked: number[] = [];
  /** Ground points of the path being drawn, (a, b) each; drawing: clicks on the ground add points. */
  private drawn: number[][] = [];
  private drawing = false;
  private paths: PathOverlay;
  private endless: Endless;
  /** Counts generations, so a chunk of endless playback for motions since replaced is dropped. */
  private generation = 0;
  readonly state: AppState;

  constructor() {
    this.viewer = new Viewer($('viewport'));
    this.playback = new Playback(this.viewer);
    this.paths = new PathOverlay(this.viewer, () => this.model?.rig ?? null);
    this.endless = new Endless({
      manifest: () => this.model?.manifest ?? null,
      motions: () => this.variations.map((v) => ({ features: v.features, frames: v.pose.frames })),
      generate: (known, frames, chunk) => this.endlessChunk(known, frames, chunk),
      grow: (features, frames) => this.grow(features, frames),
      ahead: () => this.playback.duration - this.playback.time,
      stopped: (why, failed) => {
        $<HTMLInputElement>('endless').checked = false;
        $('edit-info').textContent = failed ? 'Endless playback stopped.' : why;
        if (failed) showError('Endless playback stopped', [why]);
      },
    });
    const self = this;
    this.state = {
      status: 'starting', model: null, info: null, lastTimings: null, progress: { done: 0, total: 0 }, lastCancel: null, shown: [], points: 0, frameTime: 0,
      files: null,
      positions: (i) => Array.from(self.shownActors()[i].positions),
      displayed: (i, frame) => self.viewer.displayPoints(i, frame),
      playback: () => self.playback.snapshot(),
      camera: () => self.viewer.cameraState(),
      screen: (i, frame) => self.viewer.screenPoints(i, frame),
      bvh: (i) => self.variationBvh(i),
      edit: null,
      sources: () => self.sources().map((s) => s.label),
      endless: () => ({ on: self.endless.on, chunks: self.endless.chunks }),
      drawn: () => self.drawn.map((p) => [...p]),
    };
    this.bindControls();
  }

  private setStatus(s: AppState['status']): void {
    this.state.status = s;
    document.body.dataset.status = s;
    const busy = s === 'generating' || s === 'loading';
    $<HTMLButtonElement>('generate').disabled = busy || !this.model;
    $<HTMLButtonElement>('edit-generate').disabled = busy || !this.model;
    $<HTMLButtonElement>('cancel').disabled = s !== 'generating';
    $<HTMLSelectElement>('model-select').disabled = busy;
    $<HTMLButtonElement>('download-all').disabled = busy || !this.variations.length;
  }

  // ---- models --------------------------------------------------------------------------------

  async start(): Promise<void> {
    this.setStatus('loading');
    try {
      const first = fillModelSelect($<HTMLSelectElement>('model-select'), await fetchIndex(),
        (e) => `${e.name} (${e.joints} joints, ${e.frames} frames @ ${e.fps} fps)`);
      if (!first) {
        this.setStatus('error');
        showError('No bundled model yet', ['models/index.json lists no models: drop a model.onnx and its manifest.json to start',
          `or train one from a BVH clip: ${TRAIN_HINT}`]);
        return;
      }
      await this.open(() => fetchModel(first));
    } catch (e) {
      this.fail('Could not open the bundled model', e);
    }
  }

  /** Open a model; on any failure the previous model (if any) stays loaded. */
  private async open(get: () => Promise<ModelFiles>): Promise<void> {
    clearError();
    this.setStatus('loading');
    $('model-info').textContent = 'Loading model…';
    let source = 'this model';
    try {
      const files = await get();
      source = files.source;
      const manifest = parseManifest(files.manifest, files.source);
      // Everything that can fail on the page's side before the worker swaps its session.
      const rig = makeRig(manifest);
      const clip = clipActor(manifest, rig, files);
      const info = await this.engine.load(files.manifest, files.source, files.model, wasmThreads(), warmupMs(), files.modelName);
      const C = manifest.features.num_channels;
      const clipFeatures = files.clipFeatures?.length === C * manifest.training.clip_frames ? files.clipFeatures : null;
      const feet = new FootLocker(manifest.skeleton, manifest.frame_time, manifest.features.up_axis, clip?.pose);
      this.model = { manifest, rig, info, clip, clipFeatures, feet };
      this.setVarietyAvailable(clipFeatures !== null);
      this.variations = [];
      this.hidden.clear();
      this.endless.stop();
      $<HTMLInputElement>('endless').checked = false;
      this.lastEdit = null;
      this.state.edit = null;
      this.picked = [];
      this.drawn = [];
      this.setDrawing(false);
      this.state.files = files.used.length ? { used: files.used, ignored: files.ignored } : null;
      this.playback.frameTime = manifest.frame_time;
      this.state.model = manifest.name;
      this.state.info = info;
      this.state.points = rig.points;
      this.state.frameTime = manifest.frame_time;
      bindExportControls(manifest.frame_time);
      this.viewer.setRig(rig);
      this.applyDefaults(manifest);
      $('gen-info').textContent = '';
      $('progress').hidden = true;
      this.showMotions();
      $('model-info').textContent =
        `${manifest.name}: ${manifest.skeleton.names.length} joints, learned from ${manifest.training.source_file} ` +
        `(${manifest.training.clip_frames} frames @ ${(1 / manifest.frame_time).toFixed(1)} fps); ` +
        `${manifest.model.parameters.toLocaleString('en')} parameters; ONNX Runtime ${info.backend}, ` +
        `${info.threads} thread${info.threads > 1 ? 's' : ''}${info.crossOriginIsolated ? '' : ' (page not cross-origin isolated)'}.` +
        (files.used.length ? ` Read ${files.used.join(', ')}${files.ignored.length ? `; ignored ${files.ignored.join(', ')} (not used by the page)` : ''}.` : '');
      this.setStatus('ready');
    } catch (e) {
      $('model-info').textContent = this.model ? `Still using ${this.model.manifest.name}.` : 'No model loaded.';
      this.fail(`Could not open ${source}`, e);
    }
  }

  private applyDefaults(m: Manifest): void {
    const { mode, steps } = defaultSampler(m); // the calibrated sampler and steps (trainer/learn/calibrate_steps.py)
    $<HTMLSelectElement>('mode').value = mode;
    $<HTMLInputElement>('steps').value = String(steps);
    $<HTMLInputElement>('steps').disabled = false;
    $<HTMLInputElement>('steps').max = String(m.diffusion.timesteps);
    // The Path edit's defaults: a circle twice the skeleton's size, the clip's own speed shown.
    const rig = this.model?.rig;
    if (rig) $<HTMLInputElement>('path-radius').value = String(Number((2 * rig.size).toPrecision(2)));
    const clip = this.model?.clipFeatures;
    $<HTMLInputElement>('path-speed').placeholder = clip ? `clip's: ${(clip_travel(m, clip).perFrame / m.frame_time).toPrecision(3)}` : 'give one';
    const minSeconds = m.model.min_frames * m.frame_time;
    $<HTMLInputElement>('length').min = String(Math.ceil(minSeconds * 10) / 10);
  }

  // ---- generation ----------------------------------------------------------------------------

  /** The Variety slider works only with the clip's features (clip.f32) to start from; it starts
   *  at the model's calibrated default (manifest sampling.variety, trainer/learn/calibrate_variety.py). */
  private setVarietyAvailable(on: boolean): void {
    const v = $<HTMLInputElement>('variety');
    v.value = String(this.calibratedVariety() ?? 100);
    v.disabled = !on;
    v.title = on ? '' : 'This model folder has no clip.f32 (the training clip\'s features) to start from';
    this.showVariety();
  }

  private showVariety(): void {
    const v = Number($<HTMLInputElement>('variety').value) / 100;
    const T = this.model?.manifest.diffusion.timesteps ?? 1000, t0 = varietyStep(v, T);
    $('variety-text').textContent = (t0 === undefined ? 'fully new (from noise)' : `from the clip noised to step ${t0} of ${T}`) +
      (Math.round(v * 100) === this.calibratedVariety() ? ' (this model\'s calibrated default)' : '');
  }

  /** The model's calibrated variety in percent (manifest sampling.variety), or null when it has
   *  none or its folder has no clip features to start from (then the slider stays at 100). */
  private calibratedVariety(): number | null {
    const m = this.model, variety = m?.manifest.sampling?.variety;
    return m?.clipFeatures && variety !== undefined ? Math.round(variety * 100) : null;
  }

  /** Generate variations; `edit`: as the Edit panel asks (one inpainting request for every variation). */
  async generate(edit = false): Promise<void> {
    const model = this.model;
    if (!model || this.state.status === 'generating') return;
    clearError();
    let params: GenerateParams, request: EditRequest | null = null;
    try {
      if (edit) {
        request = readEdit(model.manifest, {
          sources: this.sources(), picked: this.picked, drawn: this.drawn, clip: model.clipFeatures,
          lengthFrames: () => readSettings(model.manifest, null).frames, loop: $<HTMLInputElement>('seamless').checked,
        });
      }
      params = readSettings(model.manifest, model.clipFeatures, request ? { frames: request.frames } : {});
      if (request) {
        params.known = tile_known(request.known, params.batch);
        if (request.start) params.starts = Array.from({ length: params.batch }, () => request!.start!);
      }
    } catch (e) {
      // A refused run leaves no trace of the previous one's status behind.
      $('progress').hidden = true;
      $('gen-info').textContent = edit ? 'Not generated: check the edit.' : 'Not generated: check the settings.';
      this.fail(edit ? 'Check the edit' : 'Check the generation settings', e, false);
      return;
    }
    this.generation++;
    this.setStatus('generating');
    const bar = $<HTMLProgressElement>('progress-bar'), text = $('progress-text');
    $('progress').hidden = false;
    bar.value = 0;
    text.textContent = 'starting…';
    const t0 = performance.now();
    this.state.progress = { done: 0, total: 0 };
    try {
      const { poses, timings } = await this.engine.generate(params, (done, total, elapsed) => {
        this.state.progress = { done, total };
        bar.value = done / total;
        const left = done ? (elapsed / done) * (total - done) / 1000 : NaN;
        text.textContent = `step ${done}/${total}, ${formatSeconds(left)} left`;
      });
      const wallMs = performance.now() - t0;
      const seconds = params.frames * model.manifest.frame_time;
      const mask = request?.known.mask ?? null;
      const locks = poses.map((raw) => this.lock(raw, mask)), lockFeet = $<HTMLInputElement>('lock-feet').checked;
      this.lastEdit = request;
      this.state.edit = request && {
        kind: request.kind, frames: request.frames, ranges: request.ranges, path: request.path, speed: request.speed, summary: request.summary,
        joints: request.joints.map((j) => model.manifest.skeleton.names[j]),
      };
      this.variations = poses.map((raw, b) => {
        const pose = lockFeet ? locks[b].pose : raw;
        return {
          features: raw.features!, mask, start: request?.start ?? null,
          pose, raw, locked: locks[b].pose, seed: params.seed, index: b, seconds,
          actor: {
            label: `${request ? `${EDIT_NAMES[request.kind]}, ` : ''}seed ${params.seed} #${b + 1}`, color: PALETTE[b % PALETTE.length],
            positions: rigPositions(model.rig, pose), frames: pose.frames,
          },
        };
      });
      const { startX0: _sent, known: _known, ...shown } = params; // startX0 and known went to the worker (their buffers are detached)
      this.state.lastTimings = { ...timings, params: shown, wallMs };
      $('gen-info').textContent =
        `${params.batch} variation${params.batch > 1 ? 's' : ''} of ${seconds.toFixed(1)} s, ${timings.netCalls} steps (${params.mode}) ` +
        `in ${(wallMs / 1000).toFixed(2)} s (${(timings.sampleMs / params.batch).toFixed(0)} ms of sampling per variation). ` +
        lockSummary(locks.map((l) => l.report));
      $('edit-info').textContent = request ? `Edit: ${request.summary}.` : '';
      this.showMotions();
      this.playback.restart();
      text.textContent = 'done';
    } catch (e) {
      if (e instanceof Cancelled) {
        this.state.lastCancel = { requestedAt: e.requestedAt, stoppedAt: e.stoppedAt, total: e.total };
        text.textContent = 'cancelled';
        $('gen-info').textContent = `Generation cancelled after ${e.stoppedAt} of ${e.total} steps.`;
      } else {
        this.fail('Generation failed', e, false);
      }
    } finally {
      this.setStatus('ready');
    }
  }

  // ---- edits -----------------------------------------------------------------------------------

  /** Locked once ("Lock feet"), then the fixed values win again: the joints whose rotations the
   *  edit fixed get them back on their fixed frames (shared/DIFFUSION.md, "After sampling"). */
  private lock<P extends LocalPose>(raw: P, mask: Float32Array | null): { pose: P; report: ReturnType<FootLocker['lock']>['report'] } {
    const model = this.model!, l = model.feet.lock(raw);
    if (!mask || l.pose === raw) return l;
    return { pose: { ...l.pose, rots: restore_fixed_rotations(model.manifest, raw, l.pose, mask).rots }, report: l.report };
  }

  /** The motions an edit can keep pieces of: the training clip (its clip.f32) and every variation. */
  private sources(): EditSource[] {
    const m = this.model;
    if (!m) return [];
    const clip = m.clipFeatures ? [{ label: 'training clip', features: m.clipFeatures, frames: m.manifest.training.clip_frames }] : [];
    // A variation as shown (locked or not): its features with the rotations foot locking changed.
    return [...clip, ...this.variations.map((v) => ({ label: v.actor.label, features: with_rotations(m.manifest, v.features, v.raw, v.pose), frames: v.pose.frames }))];
  }

  /** One chunk of endless playback (./endless.ts): the generation settings at the chunk's length,
   *  seed + chunk, never a loop; null when the variations were replaced meanwhile or it was cancelled. */
  private async endlessChunk(known: Known, frames: number, chunk: number): Promise<Float32Array[] | null> {
    const model = this.model, v = this.variations[0];
    if (!model || !v) return null;
    const my = this.generation;
    const over = { frames, seed: (v.seed + chunk) >>> 0, batch: this.variations.length };
    let settings: GenerateParams;
    try {
      settings = readSettings(model.manifest, model.clipFeatures, over);
    } catch (e) {
      throw new Error(e instanceof ModelFileError ? e.problems.join('; ') : String(e)); // a field the user changed since
    }
    const params = { ...settings, loop: false, known };
    try {
      const { poses } = await this.engine.generate(params);
      return my === this.generation ? poses.map((q) => q.features!) : null;
    } catch (e) {
      if (e instanceof Cancelled) return null;
      throw e;
    }
  }

  /** Endless playback appended frames: every variation decoded again whole (its features now
   *  `frames` long), locked, and drawn in place (the layout and the camera stay). */
  private grow(features: Float32Array[], frames: number): void {
    const model = this.model;
    if (!model || features.length !== this.variations.length) return;
    const m = model.manifest, C = m.features.num_channels, lockFeet = $<HTMLInputElement>('lock-feet').checked;
    this.variations.forEach((v, b) => {
      const old = v.pose.frames, mask = v.mask && new Float32Array(C * frames);
      if (mask && v.mask) for (let c = 0; c < C; c++) mask.set(v.mask.subarray(c * old, (c + 1) * old), c * frames);
      const raw: PoseData = { ...decode(m, denormalize(m, features[b], 1, frames), frames, v.start ?? undefined), cycle: null, features: features[b] };
      const locked = this.lock(raw, mask).pose;
      Object.assign(v, { raw, locked, pose: lockFeet ? locked : raw, features: features[b], mask, seconds: frames * m.frame_time });
      v.actor.positions = rigPositions(model.rig, v.pose);
      v.actor.frames = frames;
    });
    this.showMotions(false, false);
    $('edit-info').textContent = `Endless playback: ${(frames * m.frame_time).toFixed(1)} s so far (${this.endless.chunks} chunk${this.endless.chunks > 1 ? 's' : ''}).`;
  }

  /** Drawing a path: clicks on the ground add points; the Draw button says Finish meanwhile. */
  private setDrawing(on: boolean): void {
    this.drawing = on;
    $('path-draw').textContent = on ? 'Finish' : 'Draw';
    $('viewport').classList.toggle('drawing', on);
    if (on) this.drawn = [];
    this.showPathInfo();
  }

  private showPathInfo(): void {
    const n = this.drawn.length;
    $('path-info').textContent = this.drawing ? `Click points on the ground (${n} so far), then Finish.` : n ? `Drawn path: ${n} points.` : '';
  }

  /** What the edit fixed, shown: its ranges on the timeline, its joints highlighted (and the joints
   *  being picked), its path on the ground beside every variation that walks it. */
  private showFixed(): void {
    const model = this.model;
    if (!model) return;
    const e = this.lastEdit, parts = $<HTMLSelectElement>('edit-kind').value === 'parts';
    showFixedRanges(e && this.variations.length ? e.ranges : [], this.playback.duration);
    this.viewer.setHighlight(subtreePoints(model.rig, [...(e && this.variations.length ? e.joints : []), ...(parts ? this.picked : [])]));
    const names = this.picked.map((j) => model.manifest.skeleton.names[j]);
    $('parts-picked').textContent = names.length ? `Picked: ${names.join(', ')} (and below).` : 'Click joints on the skeleton to pick them (again: drop them).';
    const drawnNow = this.drawing || ($<HTMLSelectElement>('edit-kind').value === 'path' && $<HTMLSelectElement>('path-shape').value === 'drawn');
    if (drawnNow && (this.drawing || !e?.path)) this.paths.show(this.drawn);
    else if (e?.path && this.variations.length) {
      const first = this.shownActors().length - this.variations.length;
      this.paths.show(e.path, this.variations.map((_, i) => this.viewer.shiftOf(first + i)));
    } else this.paths.clear();
    this.playback.invalidate();
  }

  private pick(ndcX: number, ndcY: number): void {
    const model = this.model;
    if (!model) return;
    const j = pickJoint(this.viewer, model.rig, this.playback.time, ndcX, ndcY);
    if (j === null) return;
    this.picked = this.picked.includes(j) ? this.picked.filter((k) => k !== j) : [...this.picked, j];
    this.showFixed();
  }

  private addPathPoint(ndcX: number, ndcY: number): void {
    const model = this.model, p = this.viewer.groundAt(ndcX, ndcY);
    if (!model || !p) return;
    this.drawn.push(toGround(p, model.manifest.features.up_axis));
    this.showPathInfo();
    this.showFixed();
  }

  // ---- motions and downloads -----------------------------------------------------------------

  private shownActors(): Actor[] {
    const clip = this.model?.clip && $<HTMLInputElement>('show-clip').checked ? [this.model.clip] : [];
    return [...clip, ...this.variations.map((v) => v.actor)];
  }

  /** "Lock feet" toggled: show and download the locked (or generated) motions, computed once each. */
  private showLocked(on: boolean): void {
    if (!this.model) return;
    for (const v of this.variations) {
      v.pose = on ? v.locked : v.raw;
      v.actor.positions = rigPositions(this.model.rig, v.pose);
    }
    if (this.variations.length) this.showMotions(false);
    this.playback.invalidate();
  }

  /** Variation i's BVH file name, with the export options' tag. */
  private variationName(i: number): string {
    const v = this.variations[i], m = this.model!.manifest, kind = this.lastEdit?.kind;
    const name = bvhFileName(m.name, v.seed, v.seconds, v.index);
    return taggedName(kind ? name.replace(/\.bvh$/, `_${kind}.bvh`) : name, exportOptions()); // an edit says which
  }

  private variationBvh(i: number): { name: string; text: string } {
    return { name: this.variationName(i), text: bvhText(this.model!.manifest, this.variations[i].pose, exportOptions()) };
  }

  /** Variation i as GLB (export/gltf.ts), with the export options. */
  private async downloadGlb(i: number): Promise<void> {
    const v = this.variations[i], m = this.model?.manifest;
    if (!v || !m) return;
    try {
      const name = glbFileName(this.variationName(i));
      saveBytes(await motionGlb(m, v.pose, name.replace(/\.glb$/, ''), exportOptions()), name, 'model/gltf-binary');
    } catch (e) {
      this.fail('Could not write the GLB file', e, false);
    }
  }

  /** List and draw the motions; `frame`: frame them all (false keeps the user's camera);
   *  `layout`: lay them out again (false: the same motions grew, drawn where they are). */
  private showMotions(frame = true, layout = true): void {
    const actors = this.shownActors(), m = this.model!.manifest;
    if (layout) this.viewer.setActors(actors, frame);
    actors.forEach((a, i) => this.viewer.setVisible(i, !this.hidden.has(a)));
    this.playback.setDuration(Math.max(0, ...actors.map((a) => (a.frames - 1) * m.frame_time)));
    const clip = this.model?.clip && $<HTMLInputElement>('show-clip').checked;
    this.state.shown = actors.map((a, i) => {
      const isClip = !!clip && i === 0;
      return { label: a.label, frames: a.frames, kind: isClip ? 'clip' : 'variation', file: isClip ? null : this.variationName(i - (clip ? 1 : 0)), visible: !this.hidden.has(a) };
    });
    const list = $('variation-list');
    list.replaceChildren();
    const button = (text: string, cls: string, title: string, onclick: () => void) => {
      const btn = document.createElement('button');
      btn.type = 'button';
      btn.className = cls;
      btn.textContent = text;
      btn.title = title;
      btn.onclick = onclick;
      return btn;
    };
    const row = (a: Actor, cls: string) => {
      const li = document.createElement('li');
      li.className = cls + (this.hidden.has(a) ? ' hidden' : '');
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = a.color;
      const name = document.createElement('span');
      name.className = 'name';
      name.textContent = `${a.label}, ${((a.frames - 1) * m.frame_time).toFixed(1)} s`;
      li.append(sw, name);
      const drawn = actors.includes(a);
      if (drawn) {
        const hidden = this.hidden.has(a);
        li.append(
          button(hidden ? 'Show' : 'Hide', 'visibility', `${hidden ? 'Show' : 'Hide'} ${a.label}`, () => this.toggleHidden(a)),
          button('Solo', `solo${this.soloed() === a ? ' on' : ''}`, `Show only ${a.label} (again: show all)`, () => this.solo(a)));
      }
      list.appendChild(li);
      return li;
    };
    if (this.model?.clip) row(this.model.clip, 'clip');
    this.variations.forEach((v, i) => {
      const li = row(v.actor, 'variation');
      li.append(button('BVH', 'download', `Download ${this.variationName(i)}`, () => {
        try {
          const { name, text } = this.variationBvh(i);
          saveText(text, name);
        } catch (e) {
          this.fail('Could not write the BVH file', e, false);
        }
      }), button('GLB', 'glb', `Download ${glbFileName(this.variationName(i))}`, () => void this.downloadGlb(i)));
    });
    $<HTMLButtonElement>('download-all').disabled = !this.variations.length || this.state.status === 'generating';
    const sources = this.sources();
    fillSources($<HTMLSelectElement>('edit-source'), sources);
    fillSources($<HTMLSelectElement>('parts-other'), sources);
    this.showFixed();
  }

  /** The one drawn motion left visible when every other is hidden, else null. */
  private soloed(): Actor | null {
    const vis = this.shownActors().filter((a) => !this.hidden.has(a));
    return vis.length === 1 && this.shownActors().length > 1 ? vis[0] : null;
  }

  private toggleHidden(a: Actor): void {
    if (this.hidden.has(a)) this.hidden.delete(a);
    else this.hidden.add(a);
    this.showMotions(false);
  }

  /** Show only `a`; soloing the soloed motion again shows them all. */
  private solo(a: Actor): void {
    const again = this.soloed() === a;
    this.hidden.clear();
    if (!again) for (const o of this.shownActors()) if (o !== a) this.hidden.add(o);
    this.showMotions(false);
  }

  /** Every variation as BVH in one zip. */
  private downloadAll(): void {
    const m = this.model?.manifest;
    if (!m || !this.variations.length) return;
    try {
      const enc = new TextEncoder();
      const files = this.variations.map((_, i) => {
        const { name, text } = this.variationBvh(i);
        return { name, data: enc.encode(text) };
      });
      const v = this.variations[0];
      const safe = m.name.replace(/[^A-Za-z0-9_-]+/g, '_') || 'model';
      saveBytes(zipFiles(files) as BlobPart, `${safe}_seed${v.seed}_${files.length}_variations_${v.seconds.toFixed(1)}s.zip`, 'application/zip');
    } catch (e) {
      this.fail('Could not write the zip of variations', e, false);
    }
  }

  // ---- wiring --------------------------------------------------------------------------------

  private fail(headline: string, e: unknown, setError = true): void {
    if (e instanceof ManifestError) {
      showError(headline, e.problems);
    } else if (e instanceof EngineError || e instanceof ModelFileError) {
      // Their message is a one-line summary ("broken.json is not valid JSON"), the problems the details.
      showError(e.message ? `${headline}: ${e.message}` : headline, e.problems);
    } else {
      showError(headline, [e instanceof Error ? e.message : String(e)]);
    }
    if (setError) this.setStatus(this.model ? 'ready' : 'error');
  }

  private bindControls(): void {
    $('gen-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      void this.generate();
    });
    $('cancel').addEventListener('click', () => this.engine.cancel());
    $('edit-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      void this.generate(true);
    });
    for (const id of ['edit-kind', 'parts-mode', 'path-shape']) {
      $(id).addEventListener('change', () => {
        showEditFields();
        if (this.drawing && $<HTMLSelectElement>('edit-kind').value !== 'path') this.setDrawing(false);
        this.showFixed();
      });
    }
    showEditFields();
    $('parts-clear').addEventListener('click', () => { this.picked = []; this.showFixed(); });
    $('path-draw').addEventListener('click', () => {
      this.setDrawing(!this.drawing);
      if (this.drawing) $<HTMLSelectElement>('path-shape').value = 'drawn';
      showEditFields();
      this.showFixed();
    });
    $('path-clear').addEventListener('click', () => { this.drawn = []; this.setDrawing(false); this.showFixed(); });
    onStageClick(this.viewer, () => this.drawing, (x, y) => this.addPathPoint(x, y));
    onStageClick(this.viewer, () => !this.drawing && $<HTMLSelectElement>('edit-kind').value === 'parts', (x, y) => this.pick(x, y));
    $<HTMLInputElement>('endless').addEventListener('change', (ev) => {
      if ((ev.target as HTMLInputElement).checked) this.endless.start();
      else {
        this.endless.stop();
        $('edit-info').textContent = 'Endless playback stopped.';
      }
    });
    $<HTMLSelectElement>('mode').addEventListener('change', () => {
      const mode = $<HTMLSelectElement>('mode').value as SamplerMode;
      $<HTMLInputElement>('steps').disabled = mode === 'ancestral';
      // the model's calibrated count for its own sampler, 50 (the reference) for DDIM otherwise
      if (this.model && mode !== 'ancestral') $<HTMLInputElement>('steps').value = String(defaultSampler(this.model.manifest, mode).steps);
    });
    $<HTMLSelectElement>('model-select').addEventListener('change', (ev) => {
      const path = (ev.target as HTMLSelectElement).value;
      void this.open(() => fetchModel(path));
    });
    $<HTMLInputElement>('show-clip').addEventListener('change', () => this.model && this.showMotions(false));
    $<HTMLInputElement>('lock-feet').addEventListener('change', (ev) => this.showLocked((ev.target as HTMLInputElement).checked));
    $('download-all').addEventListener('click', () => this.downloadAll());
    bindExportControls(null);
    $('variety').addEventListener('input', () => this.showVariety());
    const frameAll = () => {
      this.viewer.frameAll(this.playback.time);
      this.playback.invalidate();
    };
    $('frame-all').addEventListener('click', frameAll);
    $<HTMLSelectElement>('view').addEventListener('change', (ev) => {
      this.viewer.view = (ev.target as HTMLSelectElement).value as ViewName;
      frameAll();
    });
    $<HTMLInputElement>('follow').addEventListener('change', (ev) => {
      this.viewer.follow = (ev.target as HTMLInputElement).checked;
      this.playback.invalidate();
    });
    window.addEventListener('keydown', (ev) => {
      if (ev.code === 'KeyF' && !typingIn(ev.target) && !ev.ctrlKey && !ev.metaKey && !ev.altKey) frameAll();
    });
    bindFileDrop((files) => {
      if (this.state.status === 'generating') {
        showError('Wait for the generation to finish (or cancel it) before opening another model');
        return;
      }
      void this.open(() => readDroppedFiles(files));
    });
  }
}

/**
 * The single view's controller: opens a model (bundled or dropped), runs generations in the worker
 * with a progress bar and Cancel, lists the motions (hide, solo, BVH download, download all as a
 * zip), and drives playback and the camera (frame all, preset views). The Edit panel (./edit.ts)
 * generates the same way with one inpainting request (in-between, extension, keyframes, body parts
 * picked on the skeleton, a path on the ground) and shows what it fixed (./editing.ts); endless
 * playback (./endless.ts, ./growing.ts) keeps appending chunks to the variations. The downloads
 * are ./downloads.ts, the settings form ./settings.ts, what the page holds ./motions.ts.
 * Every user-fixable failure ends up in the page's error panel, never only in the console.
 */
import { FootLocker, ManifestError, defaultSampler, lockSummary, parseManifest, tile_known } from '../../core/index';
import type { SamplerMode } from '../../core/index';
import { glbFileName } from '../../export/gltf';
import { Cancelled, Engine, EngineError } from '../../runtime/engine';
import { ModelFileError, TRAIN_HINT, fetchIndex, fetchModel, fillModelSelect, readDroppedFiles, type ModelFiles } from '../../runtime/models';
import type { GenerateParams } from '../../runtime/protocol';
import { Playback } from '../../view/playback';
import { makeRig, rigPositions } from '../../view/rig';
import { $, bindFileDrop, clearError, formatSeconds, showError, typingIn } from '../../view/ui';
import { bindExportControls } from '../../view/exportControls';
import type { ViewName } from '../../view/stage';
import { CharacterError } from '../../view/retarget';
import { Viewer, type Actor } from '../../view/viewer';
import { Character } from './character';
import { clipActor } from './clip';
import { Downloads } from './downloads';
import { EDIT_NAMES, fillSources, readEdit, type EditRequest } from './edit';
import { Editing } from './editing';
import { Endless } from './endless';
import { endlessChunk, growVariations } from './growing';
import { lock, type AppState, type Loaded, type Variation } from './motions';
import { applyDefaults, readSettings, setVarietyAvailable, showVariety, takesSummary, warmupMs, wasmThreads } from './settings';

export type { AppState } from './motions';

const PALETTE = ['#5fb3ff', '#ff9f43', '#2ed573', '#ff6b81', '#a29bfe', '#feca57', '#48dbfb', '#ff7f50'];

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
  private editing: Editing;
  private downloads: Downloads;
  private endless: Endless;
  private character: Character;
  /** Counts generations, so a chunk of endless playback for motions since replaced is dropped. */
  private generation = 0;
  readonly state: AppState;

  constructor() {
    this.viewer = new Viewer($('viewport'));
    this.playback = new Playback(this.viewer);
    this.character = new Character({
      viewer: this.viewer, poses: () => this.shownPoses(),
      skeleton: () => this.model && { skeleton: this.model.manifest.skeleton, up: this.model.manifest.features.up_axis },
    });
    this.editing = new Editing({
      viewer: this.viewer, playback: this.playback, model: () => this.model, variations: () => this.variations,
      lastEdit: () => this.lastEdit, shown: () => this.shownActors().length,
    });
    this.downloads = new Downloads({
      manifest: () => this.model?.manifest ?? null, variations: () => this.variations, editKind: () => this.lastEdit?.kind,
      fail: (headline, e) => this.fail(headline, e, false),
    });
    this.endless = new Endless({
      manifest: () => this.model?.manifest ?? null,
      motions: () => this.variations.map((v) => ({ features: v.features, frames: v.pose.frames })),
      generate: (known, frames, chunk) => endlessChunk(this.engine, this.model, this.variations, () => this.generation, known, frames, chunk),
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
      bvh: (i) => self.downloads.variationBvh(i),
      edit: null,
      sources: () => self.editing.sources().map((s) => s.label),
      endless: () => ({ on: self.endless.on, chunks: self.endless.chunks }),
      drawn: () => self.editing.drawn.map((p) => [...p]),
      character: () => self.character.state(),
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
      const info = await this.engine.load(files.manifest, files.source, files.model, wasmThreads(), warmupMs(), files.modelName, files.student);
      await this.engine.setReference(clip?.pose ?? null); // what several takes are compared with (core/takes.ts)
      const C = manifest.features.num_channels;
      const clipFeatures = files.clipFeatures?.length === C * manifest.training.clip_frames ? files.clipFeatures : null;
      const feet = new FootLocker(manifest.skeleton, manifest.frame_time, manifest.features.up_axis, clip?.pose);
      this.model = { manifest, rig, info, clip, clipFeatures, feet };
      setVarietyAvailable(this.model, clipFeatures !== null);
      this.variations = [];
      this.hidden.clear();
      this.endless.stop();
      $<HTMLInputElement>('endless').checked = false;
      this.lastEdit = null;
      this.state.edit = null;
      this.editing.reset();
      this.state.files = files.used.length ? { used: files.used, ignored: files.ignored } : null;
      this.playback.frameTime = manifest.frame_time;
      this.state.model = manifest.name;
      this.state.info = info;
      this.state.points = rig.points;
      this.state.frameTime = manifest.frame_time;
      bindExportControls(manifest.frame_time);
      this.viewer.setRig(rig);
      applyDefaults(this.model);
      $('gen-info').textContent = '';
      $('progress').hidden = true;
      await this.character.modelOpened(files.character);
      this.showMotions();
      $('model-info').textContent =
        `${manifest.name}: ${manifest.skeleton.names.length} joints, learned from ${manifest.training.source_file} ` +
        `(${manifest.training.clip_frames} frames @ ${(1 / manifest.frame_time).toFixed(1)} fps); ` +
        `${manifest.model.parameters.toLocaleString('en')} parameters` +
        `${manifest.model.student ? `, a distilled ${manifest.model.student.steps}-step student` : ''}; ONNX Runtime ${info.backend}, ` +
        `${info.threads} thread${info.threads > 1 ? 's' : ''}${info.crossOriginIsolated ? '' : ' (page not cross-origin isolated)'}.` +
        (files.used.length ? ` Read ${files.used.join(', ')}${files.ignored.length ? `; ignored ${files.ignored.join(', ')} (not used by the page)` : ''}.` : '');
      this.setStatus('ready');
    } catch (e) {
      $('model-info').textContent = this.model ? `Still using ${this.model.manifest.name}.` : 'No model loaded.';
      this.fail(`Could not open ${source}`, e);
    }
  }

  // ---- generation ----------------------------------------------------------------------------

  /** Generate variations; `edit`: as the Edit panel asks (one inpainting request for every variation). */
  async generate(edit = false): Promise<void> {
    const model = this.model;
    if (!model || this.state.status === 'generating') return;
    clearError();
    let params: GenerateParams, request: EditRequest | null = null;
    try {
      if (edit) {
        request = readEdit(model.manifest, {
          sources: this.editing.sources(), picked: this.editing.picked, drawn: this.editing.drawn, clip: model.clipFeatures,
          lengthFrames: () => readSettings(model.manifest, null).frames, loop: $<HTMLInputElement>('seamless').checked,
        });
      }
      params = readSettings(model.manifest, model.clipFeatures, request ? { frames: request.frames, takes: 1 } : {}); // an edit draws one take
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
      const l0 = performance.now();
      const locks = poses.map((raw) => lock(model, raw, mask)), lockFeet = $<HTMLInputElement>('lock-feet').checked;
      const pageLockMs = performance.now() - l0; // this page locks each variation as it arrives (shared/FOOTLOCK.md)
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
      this.state.lastTimings = { ...timings, params: shown, wallMs, pageLockMs };
      $('gen-info').textContent =
        `${params.batch} variation${params.batch > 1 ? 's' : ''} of ${seconds.toFixed(1)} s, ${timings.netCalls} steps (${params.mode}) ` +
        `in ${(wallMs / 1000).toFixed(2)} s (${(timings.sampleMs / params.batch).toFixed(0)} ms of sampling per variation). ` +
        takesSummary(timings) +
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

  /** Endless playback appended frames: every variation decoded again whole (./growing.ts) and
   *  drawn in place (the layout and the camera stay). */
  private grow(features: Float32Array[], frames: number): void {
    const model = this.model;
    if (!model || features.length !== this.variations.length) return;
    growVariations(model, this.variations, features, frames, $<HTMLInputElement>('lock-feet').checked);
    this.showMotions(false, false);
    const ft = model.manifest.frame_time;
    $('edit-info').textContent = `Endless playback: ${(frames * ft).toFixed(1)} s so far (${this.endless.chunks} chunk${this.endless.chunks > 1 ? 's' : ''}).`;
  }

  // ---- motions and downloads -----------------------------------------------------------------

  private shownActors(): Actor[] {
    const clip = this.model?.clip && $<HTMLInputElement>('show-clip').checked ? [this.model.clip] : [];
    return [...clip, ...this.variations.map((v) => v.actor)];
  }

  /** The shown motions' poses, in shownActors' order. */
  private shownPoses() {
    const clip = this.model?.clip && $<HTMLInputElement>('show-clip').checked ? [this.model.clip.pose] : [];
    return [...clip, ...this.variations.map((v) => v.pose)];
  }

  /** Files with a character and no model: show it on the motions; the model stays. */
  private async openCharacter(files: File[]): Promise<void> {
    clearError();
    try {
      await this.character.drop(files);
      this.playback.invalidate();
    } catch (e) {
      this.fail('Could not use the dropped character', e, false);
    }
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

  /** List and draw the motions; `frame`: frame them all (false keeps the user's camera);
   *  `layout`: lay them out again (false: the same motions grew, drawn where they are). */
  private showMotions(frame = true, layout = true): void {
    const actors = this.shownActors(), m = this.model!.manifest;
    if (layout) {
      this.viewer.setActors(actors, frame);
      this.character.layout();
    }
    actors.forEach((a, i) => this.viewer.setVisible(i, !this.hidden.has(a)));
    this.playback.setDuration(Math.max(0, ...actors.map((a) => (a.frames - 1) * m.frame_time)));
    const clip = this.model?.clip && $<HTMLInputElement>('show-clip').checked;
    this.state.shown = actors.map((a, i) => {
      const isClip = !!clip && i === 0;
      return { label: a.label, frames: a.frames, kind: isClip ? 'clip' : 'variation', file: isClip ? null : this.downloads.variationName(i - (clip ? 1 : 0)), visible: !this.hidden.has(a) };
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
      const name = this.downloads.variationName(i);
      li.append(button('BVH', 'download', `Download ${name}`, () => this.downloads.downloadBvh(i)),
        button('GLB', 'glb', `Download ${glbFileName(name)}`, () => void this.downloads.downloadGlb(i)));
    });
    $<HTMLButtonElement>('download-all').disabled = !this.variations.length || this.state.status === 'generating';
    const sources = this.editing.sources();
    fillSources($<HTMLSelectElement>('edit-source'), sources);
    fillSources($<HTMLSelectElement>('parts-other'), sources);
    this.editing.showFixed();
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

  // ---- wiring --------------------------------------------------------------------------------

  private fail(headline: string, e: unknown, setError = true): void {
    if (e instanceof ManifestError) {
      showError(headline, e.problems);
    } else if (e instanceof EngineError || e instanceof ModelFileError || e instanceof CharacterError) {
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
    this.editing.bindControls();
    $<HTMLInputElement>('endless').addEventListener('change', (ev) => {
      if ((ev.target as HTMLInputElement).checked) this.endless.start();
      else {
        this.endless.stop();
        $('edit-info').textContent = 'Endless playback stopped.';
      }
    });
    $<HTMLSelectElement>('mode').addEventListener('change', () => {
      const mode = $<HTMLSelectElement>('mode').value as SamplerMode;
      $<HTMLInputElement>('steps').disabled = mode === 'ancestral' || mode === 'distilled'; // the student runs only its own steps
      // the model's calibrated count for its own sampler, 50 (the reference) for DDIM otherwise
      if (this.model && mode !== 'ancestral') $<HTMLInputElement>('steps').value = String(defaultSampler(this.model.manifest, mode).steps);
    });
    $<HTMLSelectElement>('model-select').addEventListener('change', (ev) => {
      const path = (ev.target as HTMLSelectElement).value;
      void this.open(() => fetchModel(path));
    });
    $<HTMLInputElement>('show-clip').addEventListener('change', () => this.model && this.showMotions(false));
    $<HTMLInputElement>('lock-feet').addEventListener('change', (ev) => this.showLocked((ev.target as HTMLInputElement).checked));
    $('download-all').addEventListener('click', () => this.downloads.downloadAll());
    bindExportControls(null);
    $('variety').addEventListener('input', () => showVariety(this.model));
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
    }, (files) => void this.openCharacter(files));
  }
}

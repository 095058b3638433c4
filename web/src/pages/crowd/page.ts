/**
 * The crowd page's controller: opens a bundled model or dropped / picked model files, generates
 * a crowd through the queue and its worker with one progress bar, places each agent as its
 * motion arrives, animates them all with the shared transport (Playback: play, scrubber, speed,
 * frame stepping, fps), lets a click select an agent (a panel at the top of the side panel with
 * its own viewer, regenerate with a new seed, BVH download, hide or solo it), frames the crowd
 * from a camera preset, and downloads the whole crowd as a zip (./downloads.ts). The crowd form
 * is read by ./settings.ts; an agent and what tests read back are ./agents.ts; the agent's panel
 * and hiding agents ./agentPanel.ts. Every failure a user can act on lands in the page's error
 * panel, over the stage.
 *
 * Timeline: every agent starts at time 0 and the timeline is as long as the longest agent
 * (timeline.ts, crowdDuration); shorter agents repeat within it, and at its end the whole crowd
 * starts over together (the transport's Loop) or stops.
 */
import { FootLocker, ManifestError, closenessStep, decode, denormalize, lockSummary, loopPad, makeDiffusion, parseManifest } from '../../core/index';
import type { Manifest, Placement } from '../../core/index';
import { Cancelled, EngineError } from '../../runtime/engine';
import { EnginePool } from '../../runtime/pool';
import { ModelFileError, fetchIndex, fetchModel, fillModelSelect, readDroppedFiles, type ModelFiles } from '../../runtime/models';
import type { PoseData } from '../../runtime/protocol';
import { CrowdRenderer, softwareRenderer } from '../../view/crowdRenderer';
import { CharacterError } from '../../view/retarget';
import { Playback, busyFrameMs, type Drawable } from '../../view/playback';
import { makeRig, type Rig } from '../../view/rig';
import { VIEWS, type ViewName } from '../../view/stage';
import { $, bindFileDrop, clearError, formatSeconds, showError, typingIn } from '../../view/ui';
import { bindExportControls } from '../../view/exportControls';
import { posed, type Agent, type CrowdState } from './agents';
import { AgentPanel } from './agentPanel';
import { CrowdCharacter } from './character';
import { aim, readDirection, showDirectionFields, straightWalk, travelAngle, type Direction } from './direction';
import { CrowdDownloads } from './downloads';
import { Placer, footprintOfTrack, rootTrack } from './placement';
import { GenerationQueue, modeFor, planCrowd, type AgentSpec, type CrowdSettings, type QueueModel } from './queue';
import { RunStats } from './runStats';
import { batchSize, crowdSampler, poolSize, readSettings, workersText } from './settings';
import { Visibility, crowdDuration } from './timeline';

export type { CrowdState } from './agents';

/** Agents the stage holds at most. */
const CAPACITY = 500;
/** The crowd's Takes at load: one per agent (issue 16's crowd times); the single view starts at the model's sampling.takes. */
const CROWD_TAKES = 1;

export class CrowdPage {
  private shape = poolSize();
  private engine = new EnginePool(this.shape.workers);
  private manifest: Manifest | null = null;
  private rig: Rig | null = null;
  /** "Lock feet": each agent's motion locked once, against the training clip (shared/FOOTLOCK.md). */
  private feet: FootLocker | null = null;
  /** New agents that arrived before a lower index did, and the next index to place: agents are placed
   *  in index order, whatever order the workers finish in, so a seed gives the same crowd. */
  private waiting = new Map<number, { spec: AgentSpec; raw: PoseData }>();
  private nextToPlace = 0;
  private queueModel: QueueModel | null = null;
  private queue: GenerationQueue | null = null;
  private renderer: CrowdRenderer | null = null;
  private placer: Placer | null = null;
  private agents: (Agent | null)[] = [];
  private playback: Playback | null = null;
  private visibility = new Visibility();
  private stats = { frames: 0, frameMs: 0, poseMs: 0, drawMs: 0, since: performance.now() };
  private runSettings: CrowdSettings | null = null;
  private run = new RunStats();
  private cancelled = false;
  private framedRadius = 0;
  /** Where the herd goes (./direction.ts), as the last Generate read it. */
  private direction: Direction = { kind: 'mill' };
  /** The selected agent's panel, and hiding agents on the stage. */
  private panel = new AgentPanel({
    visibility: this.visibility, state: () => this.state, manifest: () => this.manifest, rig: () => this.rig, agents: () => this.agents,
    renderer: () => this.renderer, playback: () => this.playback,
  });
  /** The selected agent's and the whole crowd's BVH and GLB downloads. */
  private downloads = new CrowdDownloads({
    manifest: () => this.manifest, agents: () => this.agents, selected: () => this.state.selected, fail: (headline, e) => this.fail(headline, e),
  });
  /** The agents drawn as the model's (or a dropped) character, or as sticks. */
  private character = new CrowdCharacter({
    renderer: () => this.renderer, manifest: () => this.manifest, state: () => this.state, fail: (headline, e) => this.fail(headline, e),
    invalidate: () => this.playback?.invalidate(),
  });
  readonly state: CrowdState;

  constructor() {
    const self = this;
    this.state = {
      status: 'starting', model: null, info: null, files: null, character: null, count: 0, shown: 0, progress: 0, selected: null, glRenderer: null, lastRun: null,
      timing: () => {
        const s = self.stats, n = Math.max(1, s.frames);
        return { frames: s.frames, frameMs: s.frames ? (performance.now() - s.since) / s.frames : 0, poseMs: s.poseMs / n, drawMs: s.drawMs / n };
      },
      resetTiming: () => { self.stats = { frames: 0, frameMs: 0, poseMs: 0, drawMs: 0, since: performance.now() }; },
      screenOf: (i) => self.renderer?.screenOf(i) ?? null,
      rootOf: (i) => self.renderer?.rootOf(i) ?? null,
      placements: () => self.agents.flatMap((g, index) => {
        const fp = self.placer?.footprints[index];
        return g && fp ? [{ index, ...g.placement, radius: fp.radius, ca: fp.ca, cb: fp.cb }] : [];
      }),
      transport: () => self.playback?.snapshot() ?? null,
      camera: () => (self.renderer ? [...self.renderer.camera.position.toArray(), ...self.renderer.controls.target.toArray()] : null),
      hidden: () => self.visibility.list(),
      locked: () => self.agents.filter((g) => g && g.pose.rots !== g.raw.rots).length,
      bodiesShown: () => self.renderer?.bodiesShown() ?? 0,
      replicate: (n) => self.replicate(n),
    };
    this.bind();
  }

  private setStatus(s: CrowdState['status']): void {
    this.state.status = s;
    document.body.dataset.status = s;
    const busy = s === 'generating' || s === 'loading';
    $<HTMLButtonElement>('generate').disabled = busy || !this.manifest;
    $<HTMLButtonElement>('cancel').disabled = s !== 'generating';
    $<HTMLSelectElement>('model-select').disabled = busy;
    $<HTMLInputElement>('file-input').disabled = busy;
    $<HTMLButtonElement>('download-zip').disabled = busy || !this.agents.some((g) => g);
    $<HTMLButtonElement>('download-zip-glb').disabled = busy || !this.agents.some((g) => g);
    $<HTMLButtonElement>('agent-regenerate').disabled = s === 'loading';
  }

  /**
   * Show a failure under `headline`. A ManifestError's problems are its details; an EngineError's
   * or ModelFileError's message is a one-line summary ("clip.bvh is a clip, not a model"), said
   * after the headline unless it is the headline itself (the settings' own error).
   */
  private fail(headline: string, e: unknown): void {
    if (e instanceof ManifestError) showError(headline, e.problems);
    else if (e instanceof EngineError || e instanceof ModelFileError || e instanceof CharacterError) {
      showError(e.message && e.message !== headline ? `${headline}: ${e.message}` : headline, e.problems);
    } else showError(headline, [e instanceof Error ? e.message : String(e)]);
  }

  // ---- model -----------------------------------------------------------------------------------

  async start(): Promise<void> {
    this.setStatus('loading');
    try {
      const first = fillModelSelect($<HTMLSelectElement>('model-select'), await fetchIndex(),
        (e) => `${e.name} (${e.joints} joints)`, new URLSearchParams(location.search).get('model'));
      if (!first) throw new ModelFileError('No bundled model yet', ['models/index.json lists no models: drop a model.onnx and its manifest.json to start']);
      await this.open(() => fetchModel(first), `models/${first}`);
    } catch (e) {
      this.setStatus('error');
      this.fail('Could not open the bundled model', e);
    }
  }

  /** Open a model (`what` names it in messages); on any failure the previous model stays open. */
  private async open(get: () => Promise<ModelFiles>, what: string): Promise<void> {
    clearError();
    this.setStatus('loading');
    const before = $('model-info').textContent;
    $('model-info').textContent = 'Loading model…';
    try {
      const files = await get();
      const m = parseManifest(files.manifest, files.source);
      // The model's character (model folder: character.glb) loads meanwhile; a failure only costs the bodies.
      const character = this.character.load(files.character, m, CAPACITY);
      const info = await this.engine.load(files.manifest, files.source, files.model, this.shape.threads, 0, files.modelName, files.student);
      const C = m.features.num_channels, clipFrames = m.training.clip_frames;
      const clip = files.clipFeatures && files.clipFeatures.length === C * clipFrames ? files.clipFeatures : null;
      const clipPose = clip ? decode(m, denormalize(m, clip, 1, clipFrames), clipFrames, m.start) : null;
      await this.engine.setReference(clipPose); // what an agent's takes are compared with (core/takes.ts)
      this.cancelCrowd();
      this.manifest = m;
      this.rig = makeRig(m);
      this.feet = new FootLocker(m.skeleton, m.frame_time, m.features.up_axis, clipPose ?? undefined);
      this.queueModel = {
        diffusion: makeDiffusion(m.diffusion), channels: C, frameTime: m.frame_time, minFrames: m.model.min_frames,
        loopPad: loopPad(m), eta: m.sampling?.eta ?? 0, clip, clipFrames, sampler: crowdSampler(m).mode, sampling: m.sampling,
        studentSteps: m.model.student?.steps,
      };
      this.lockInWorkers($<HTMLInputElement>('lock-feet').checked);
      // Every agent as good as a variation in the single view: the model's calibrated sampler and
      // step count (trainer/learn/calibrate_steps.py) are the default, never fewer.
      $<HTMLInputElement>('steps').value = String(crowdSampler(m).steps);
      this.queue = new GenerationQueue(this.queueModel, (job, onStep) => this.engine.generate(job, onStep).then((r) => {
        this.run.batch(r.timings);
        return r.poses;
      }), {
        agent: (spec, pose) => this.arrive(spec, pose),
        progress: (done, total) => this.progress(done, total),
        idle: (err) => this.idle(err),
      }, batchSize(), this.engine.size);
      const viewport = $('viewport');
      this.renderer?.renderer.dispose();
      viewport.replaceChildren();
      this.renderer = new CrowdRenderer(viewport, this.rig, CAPACITY);
      this.renderer.controls.addEventListener('change', () => this.playback?.invalidate());
      this.playback ??= this.startPlayback();
      this.playback.frameTime = m.frame_time;
      bindExportControls(m.frame_time);
      this.panel.reset();
      this.panel.select(null);
      this.renderer.shadows = $<HTMLInputElement>('shadows').checked;
      // Solid instanced bones unless the browser renders on the CPU, where one set of lines is far cheaper.
      const gpu = softwareRenderer(this.renderer.renderer.getContext());
      this.state.glRenderer = gpu.name;
      $<HTMLInputElement>('solid-bones').checked = !gpu.software;
      this.renderer.boneStyle = gpu.software ? 'lines' : 'mesh';
      this.renderer.poser.carry = $<HTMLInputElement>('carry').checked;
      this.character.use(await character);
      this.agents = [];
      this.visibility.showAll();
      this.panel.showHidden();
      this.updateDuration();
      $('gen-info').textContent = '';
      $('progress').hidden = true;
      // Closeness starts at the model's calibrated default: 1 - manifest sampling.variety (trainer/learn/calibrate_variety.py).
      const closeness = $<HTMLInputElement>('closeness');
      closeness.disabled = !clip;
      closeness.value = String(clip ? Math.round((1 - (m.sampling?.variety ?? 1)) * 100) : 0);
      closeness.dispatchEvent(new Event('input'));
      // Takes start at CROWD_TAKES, not the model's sampling.takes as in the single view: each take is a
      // whole sampling of every agent (the spider's 3 took 200 agents from 9 s to 48 s, docs/benchmarks.md
      // "Crowd: calibrated steps"); they need the clip to compare with.
      const takes = $<HTMLInputElement>('takes');
      takes.disabled = !clip;
      takes.value = String(CROWD_TAKES);
      this.state.model = m.name;
      this.state.info = info;
      this.state.files = files.used.length ? { used: files.used, ignored: files.ignored } : null;
      $('model-info').textContent = `${m.name}: ${m.skeleton.names.length} joints, ${(1 / m.frame_time).toFixed(1)} fps, ` +
        `${m.model.parameters.toLocaleString('en')} parameters${m.model.student ? `, a distilled ${m.model.student.steps}-step student` : ''}; ` +
        `ONNX Runtime wasm, ${workersText(this.engine.size, info.threads)}` +
        (clip ? '.' : '; no training clip features, so closeness and takes are unavailable.') +
        (files.used.length ? ` Read ${files.used.join(', ')}${files.ignored.length ? `; ignored ${files.ignored.join(', ')} (not used by the page)` : ''}.` : '');
      this.setStatus('ready');
    } catch (e) {
      this.setStatus(this.manifest ? 'ready' : 'error');
      $('model-info').textContent = this.manifest ? before : 'No model loaded.';
      this.fail(`Could not open ${what}`, e);
    }
  }

  /** Dropped or picked files: open them as a model, unless the page is busy. */
  private openFiles(files: File[]): void {
    if (!files.length) return;
    if (this.state.status === 'generating' || this.state.status === 'loading') {
      showError(this.state.status === 'generating' ? 'Cancel the crowd (or let it finish) before opening another model'
        : 'Wait until the model being opened is ready');
      return;
    }
    void this.open(() => readDroppedFiles(files), 'the dropped files');
  }

  /**
   * The shared transport, drawing the current crowd renderer (it is replaced with each model, so
   * the viewport stands in for its canvas). While the workers sample, it draws so that drawing takes
   * about a tenth of the time (view/playback.ts busyFrameMs: every 0.5 to 4 s, by what the last
   * draw cost): on a machine without a GPU the drawing and the sampling share the CPU, and new
   * agents still show up; otherwise every animation frame.
   */
  private startPlayback(): Playback {
    const self = this;
    const stage: Drawable = {
      render: (t) => this.draw(t),
      get controls() { return self.renderer!.controls; },
      canvas: $('viewport'),
      software: false,
    };
    const playback: Playback = new Playback(stage, { minFrameMs: () => (this.state.status === 'generating' ? busyFrameMs(playback.drawCost) : 0) });
    return playback;
  }

  /** Timeline length: the longest agent's (timeline.ts). */
  private updateDuration(): void {
    if (!this.playback || !this.manifest) return;
    this.playback.setDuration(crowdDuration(this.agents.flatMap((g) => (g ? [g.pose.frames] : [])), this.manifest.frame_time));
  }

  // ---- generation ------------------------------------------------------------------------------

  generate(): void {
    const m = this.manifest;
    if (!m || !this.queue || !this.renderer || this.state.status === 'generating') return;
    clearError();
    let s: CrowdSettings, direction: Direction, walk: ReturnType<typeof straightWalk> | null;
    try {
      s = readSettings(m, !!this.queueModel?.clip);
      direction = readDirection();
      walk = direction.kind === 'mill' ? null : straightWalk(m, this.queueModel!.clip);
    } catch (e) {
      // Refused: the old run's status goes, so that it does not read as this run's result.
      $('progress').hidden = true;
      $('gen-info').textContent = '';
      this.fail('Check the crowd settings', e);
      return;
    }
    this.cancelCrowd();
    this.direction = direction;
    this.queueModel!.walk = walk;
    this.renderer.clear();
    this.agents = new Array(s.count).fill(null);
    this.placer = new Placer(s.seed, s.count);
    this.waiting.clear();
    this.nextToPlace = 0;
    this.visibility.showAll();
    this.panel.showHidden();
    this.updateDuration();
    this.panel.select(null);
    $('gen-info').textContent = '';
    this.state.count = s.count;
    this.state.shown = 0;
    this.runSettings = s;
    this.run.reset();
    this.setStatus('generating');
    $('progress').hidden = false;
    this.queue.add(planCrowd(s, this.queueModel!).map((a) => (direction.kind === 'mill' ? a : { ...a, direction })));
  }

  private cancelCrowd(): void {
    if (this.queue?.busy) {
      this.cancelled = true;
      this.queue.clear();
      this.engine.cancel();
    }
  }

  private progress(done: number, total: number): void {
    const frac = total ? done / total : 0, elapsed = this.run.wallMs / 1000;
    this.state.progress = frac;
    $<HTMLProgressElement>('progress-bar').value = frac;
    const left = frac > 0.01 ? elapsed * (1 - frac) / frac : NaN;
    $('progress-text').textContent = `${this.state.shown}/${this.agents.length} agents, ${formatSeconds(left)} left`;
  }

  /** A motion arrived: place the agent and show it; a regeneration at its old spot first, a new agent
   *  once every lower index is placed (Placer places in index order: two workers may finish out of it). */
  private arrive(spec: AgentSpec, raw: PoseData): void {
    const t0 = performance.now();
    if (this.agents[spec.index]) {
      this.place(spec, raw);
    } else {
      this.waiting.set(spec.index, { spec, raw });
      for (let w = this.waiting.get(this.nextToPlace); w; w = this.waiting.get(this.nextToPlace)) {
        this.waiting.delete(this.nextToPlace++);
        this.place(w.spec, w.raw);
      }
    }
    this.run.arrived(performance.now() - t0);
  }

  /** The run ended (done, cancelled or failed): the agents still waiting for a lower index are placed, in index order. */
  private placeWaiting(): void {
    for (const i of [...this.waiting.keys()].sort((a, b) => a - b)) {
      const w = this.waiting.get(i)!;
      this.waiting.delete(i);
      this.place(w.spec, w.raw);
    }
  }

  /** An agent's motion arrived: lock its feet, place it, show it. */
  private place(spec: AgentSpec, raw: PoseData): void {
    const m = this.manifest!, rig = this.rig!, placer = this.placer!, r = this.renderer!;
    // Locked only while "Lock feet" is on (showLocked locks the others when it is turned on), by the
    // worker when it had the feet (GenerateParams.feet).
    if (raw.locked) this.feet!.adopt(raw, raw.locked.rots, raw.locked.report);
    const lock = $<HTMLInputElement>('lock-feet').checked ? this.feet!.lock(raw) : null, pose = lock ? lock.pose : raw;
    const old = this.agents[spec.index];
    const track = rootTrack(pose.trans, pose.frames, pose.joints, m.features.up_axis);
    const fp = footprintOfTrack(track, rig.size / 2);
    const first = placer.discRadius === 0;
    const regen = old ? old.regenerations + 1 : 0;
    // A herd going somewhere: each walker turned to head that way from where it stands.
    const aimed = this.queueModel?.walk ? aim(this.direction, travelAngle(track)) ?? undefined : undefined;
    const placement: Placement = placer.place(spec.index, fp, old?.placement, regen, aimed);
    if (first) this.frame();
    const agent: Agent = { spec, pose, raw, lock: lock?.report ?? null, cycle: pose.cycle, placement, regenerations: regen };
    this.agents[spec.index] = agent;
    if (!this.visibility.isHidden(spec.index)) r.setAgent(spec.index, posed(agent));
    this.state.shown = this.agents.filter((g) => g).length;
    this.updateDuration();
    this.playback?.invalidate();
    if (this.state.selected === spec.index) this.panel.select(spec.index);
  }

  private idle(err: unknown): void {
    this.placeWaiting();
    const s = this.runSettings;
    if (err && !(err instanceof Cancelled)) this.fail('Generation failed', err);
    if (s && !err && !this.cancelled && this.state.shown === this.agents.length) {
      const wallMs = this.run.wallMs;
      this.state.lastRun = {
        count: s.count, steps: s.steps, wallMs, batches: this.run.batches, netCalls: this.run.netCalls, times: { ...this.run.times }, loop: s.loop, closeness: s.closeness, takes: s.takes,
        seconds: this.agents.map((g) => g!.spec.frames * this.manifest!.frame_time),
      };
      $('gen-info').textContent = `${s.count} agents in ${(wallMs / 1000).toFixed(1)} s (${this.run.batches} batches, ${s.steps} ${modeFor(this.queueModel!, s.steps)} steps` +
        `${s.closeness ? `, from the clip at step ${closenessStep(s.closeness, this.manifest!.diffusion.timesteps)}` : ''}${s.loop ? ', seamless loops' : ''}` +
        `${s.takes > 1 && !this.queueModel?.walk ? `, each the kept one of ${s.takes} takes` : ''}). ` +
        lockSummary(this.agents.flatMap((g) => (g?.lock ? [g.lock] : [])));
      // Re-frame only when the crowd outgrew the first view (the user may have moved the camera).
      if (this.placer!.discRadius > this.framedRadius * 1.05) this.frame();
    }
    const what = this.cancelled || err instanceof Cancelled ? 'cancelled' : err ? 'failed' : 'done';
    $('progress-text').textContent = `${this.state.shown}/${this.agents.length} agents, ${what}`;
    this.cancelled = false;
    this.runSettings = null;
    this.setStatus('ready');
  }

  /** Fit the stage to the crowd disc, the camera looking from the chosen preset. */
  private frame(): void {
    this.framedRadius = this.placer!.discRadius;
    this.renderer!.frame(this.framedRadius, this.view());
    this.playback?.invalidate();
  }

  /** "Frame all" (button, key F, a new preset): every shown agent in view, from the chosen preset. */
  private frameAll(): void {
    this.renderer?.frameAll(this.view());
    this.playback?.invalidate();
  }

  private view(): ViewName {
    const v = $<HTMLSelectElement>('view').value;
    return v in VIEWS ? (v as ViewName) : 'perspective';
  }

  // ---- one agent -------------------------------------------------------------------------------

  private regenerate(): void {
    const i = this.state.selected, agent = i === null ? null : this.agents[i];
    if (!agent || !this.queue || !this.manifest) return;
    clearError();
    const seed = crypto.getRandomValues(new Uint32Array(1))[0];
    let closeness = agent.spec.closeness, loop = agent.spec.loop, steps = agent.spec.steps, takes = agent.spec.takes ?? 1;
    try {
      const s = readSettings(this.manifest, !!this.queueModel?.clip);
      ({ closeness, loop, steps, takes } = s);
    } catch { /* keep the agent's own settings when the form is not valid */ }
    if (!this.queue.busy) {
      this.run.reset();
      this.setStatus('generating');
      $('progress').hidden = false;
    }
    this.queue.add([{ ...agent.spec, seed, variant: 0, closeness, loop, steps, takes }], true);
  }

  /** "Lock feet" toggled: every agent drawn and exported locked (or as generated), each locked once. */
  private showLocked(on: boolean): void {
    this.lockInWorkers(on);
    this.agents.forEach((g, i) => {
      if (!g || !this.feet) return;
      if (on) {
        const lock = this.feet.lock(g.raw);
        const pose: PoseData = { ...lock.pose, cycle: g.cycle };
        g.pose = pose;
        g.lock = lock.report;
      } else {
        g.pose = g.raw;
      }
      if (!this.visibility.isHidden(i)) this.renderer?.setAgent(i, posed(g));
    });
    if (this.state.selected !== null) this.panel.select(this.state.selected);
    this.playback?.invalidate();
  }

  /** The workers lock the motions they generate while "Lock feet" is on and the clip's feet are known (else the page locks them on arrival). */
  private lockInWorkers(on: boolean): void {
    const feet = on ? this.feet?.referenceFeet() : null;
    if (this.queueModel) this.queueModel.lockFeet = feet && typeof feet !== 'string' ? feet : null;
  }

  /** Benchmark aid: n agents reusing the generated motions, placed afresh with the same seed. */
  private replicate(n: number): void {
    const src = this.agents.filter((g): g is Agent => !!g), r = this.renderer, m = this.manifest;
    if (!src.length || !r || !m) throw new Error('replicate: generate a crowd first');
    const count = Math.min(500, n);
    this.cancelCrowd();
    r.clear();
    this.placer = new Placer(src[0].spec.seed, count);
    this.agents = new Array(count).fill(null);
    this.visibility.showAll();
    this.panel.showHidden();
    this.panel.select(null);
    for (let i = 0; i < count; i++) {
      const g = src[i % src.length];
      this.arrive({ ...g.spec, index: i }, { ...g.raw, cycle: g.cycle });
    }
    this.state.count = count;
    this.frame();
  }

  // ---- wiring and the animation loop ------------------------------------------------------------

  private bind(): void {
    $('crowd-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      this.generate();
    });
    $('cancel').addEventListener('click', () => this.cancelCrowd());
    $('download-zip').addEventListener('click', () => this.downloads.downloadZip());
    $('agent-regenerate').addEventListener('click', () => this.regenerate());
    $('agent-download').addEventListener('click', () => this.downloads.downloadAgent());
    $('agent-download-glb').addEventListener('click', () => void this.downloads.downloadGlb(false));
    $('download-zip-glb').addEventListener('click', () => void this.downloads.downloadGlb(true));
    bindExportControls(null);
    $('agent-close').addEventListener('click', () => this.panel.select(null));
    $('agent-hide').addEventListener('click', () => this.panel.toggleHidden());
    $('agent-solo').addEventListener('click', () => this.panel.solo());
    $('show-all').addEventListener('click', () => this.panel.applyVisibility(this.visibility.showAll()));
    $<HTMLSelectElement>('model-select').addEventListener('change', (ev) => {
      const path = (ev.target as HTMLSelectElement).value;
      void this.open(() => fetchModel(path), `models/${path}`);
    });
    bindFileDrop((files) => this.openFiles(files), (files) => void this.character.drop(files));
    const closeness = $<HTMLInputElement>('closeness');
    const showCloseness = () => {
      const c = Number(closeness.value) / 100, T = this.manifest?.diffusion.timesteps ?? 1000;
      const t0 = closenessStep(c, T);
      $('closeness-text').textContent = t0 === undefined ? 'fully new' : `from the clip noised to step ${t0} of ${T}`;
    };
    closeness.addEventListener('input', showCloseness);
    $('direction').addEventListener('change', showDirectionFields);
    showDirectionFields();
    showCloseness();
    // Stage options: each applies to the current renderer and asks for a draw (even while paused).
    const option = (id: string, apply: (r: CrowdRenderer, on: boolean) => void) => $<HTMLInputElement>(id).addEventListener('change', (ev) => {
      if (this.renderer) apply(this.renderer, (ev.target as HTMLInputElement).checked);
      this.playback?.invalidate();
    });
    option('carry', (r, on) => { r.poser.carry = on; });
    $<HTMLInputElement>('lock-feet').addEventListener('change', (ev) => this.showLocked((ev.target as HTMLInputElement).checked));
    option('solid-bones', (r, on) => { r.boneStyle = on ? 'mesh' : 'lines'; });
    option('bodies', (r, on) => { r.showBodies = on; });
    option('shadows', (r, on) => { r.shadows = on; });
    $('frame-all').addEventListener('click', () => this.frameAll());
    $('view').addEventListener('change', () => this.frameAll());
    window.addEventListener('keydown', (ev) => {
      if (ev.code !== 'KeyF' || typingIn(ev.target) || ev.ctrlKey || ev.metaKey || ev.altKey) return;
      ev.preventDefault();
      this.frameAll();
    });
    // A click (not an orbit drag) selects the agent under the mouse.
    const vp = $('viewport');
    let down: [number, number] | null = null;
    vp.addEventListener('pointerdown', (ev) => { down = [ev.clientX, ev.clientY]; });
    vp.addEventListener('pointerup', (ev) => {
      if (!down || Math.hypot(ev.clientX - down[0], ev.clientY - down[1]) > 5 || !this.renderer) return;
      down = null;
      this.panel.select(this.renderer.pick(ev.clientX, ev.clientY));
      // The agent's panel is the side panel's first section: bring it into view.
      if (this.state.selected !== null) $('panel').scrollTo({ top: 0 });
    });
  }

  /** Draw the crowd at playback time `time` (Playback calls this), and the selected agent's viewer. */
  private draw(time: number): void {
    if (!this.renderer) return;
    const t = this.renderer.render(time);
    this.stats.frames++;
    this.stats.poseMs += t.poseMs;
    this.stats.drawMs += t.drawMs;
    if (this.stats.frames % 30 === 0) {
      const f = this.state.timing();
      $('frame-text').textContent = `${f.frameMs.toFixed(1)} ms/frame, posing ${f.poseMs.toFixed(1)} ms`;
    }
    this.panel.render(time);
  }
}

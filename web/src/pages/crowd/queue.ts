/**
 * The crowd's generation queue: turns N agent specs into batches for the sampling worker, runs
 * them one after another, reports ONE progress fraction for everything queued, and hands each
 * agent over as soon as its batch finishes. A regeneration jumps to the front of the queue.
 *
 * An agent is variant b of user seed S (sample seed sampleSeed(S, b), shared/DIFFUSION.md); a
 * batch is a run of agents with consecutive variants of one seed and identical settings, sent
 * with batch seed S + b0 * 0x9E3779B9 so its sample k is exactly variant b0 + k.
 *
 * Work is counted in frame-steps (agents x frames seen by the net x steps), which is what a
 * network call costs, so the bar moves evenly over batches of different lengths.
 */
import { SAMPLE_MIX, clipOffset, clipWindow, closenessStep, sampleSeed, sampleTimesteps, smoothing_for, take_seed, tile_known } from '../../core/index';
import type { Diffusion, Feet, Known, SamplerMode } from '../../core/index';
import type { AgentSpec } from '../../export/crowd';
import type { GenerateParams, PoseData } from '../../runtime/protocol';

export type { AgentSpec };

export interface CrowdSettings {
  count: number;
  seed: number;
  /** Length range, seconds; each agent's length is drawn uniformly from it. */
  minSeconds: number;
  maxSeconds: number;
  steps: number;
  loop: boolean;
  closeness: number;
  /** Takes per agent (core/takes.ts): each agent the take of its `takes` that shows most of the clip. */
  takes: number;
}

/** What the queue needs from the model: schedule, channels, the clip for SDEdit, the length rules. */
export interface QueueModel {
  diffusion: Diffusion;
  channels: number;
  frameTime: number;
  minFrames: number;
  /** Frames of circular padding loopNet adds on each side (loopPad(manifest)). */
  loopPad: number;
  eta: number;
  /** The sampler every agent uses: the model's calibrated one (core defaultSampler); see modeFor. */
  sampler: SamplerMode;
  /** The steps of the model's distilled student (manifest model.student.steps), when it has one. */
  studentSteps?: number;
  /** Normalized clip features (C, clipFrames), or null when the model folder has none. */
  clip: Float32Array | null;
  clipFrames: number;
  /** The manifest's sampling object, for the output smoothing of each agent's variety (1 - closeness;
   *  core/smoothing.ts smoothing_for); absent: the worker uses the manifest's sampling.smoothing. */
  sampling?: { smoothing?: number; smoothing_by_variety?: number[][] };
  /** Every agent walks a path (./direction.ts): the request of an L-frame motion, or absent. */
  walk?: ((L: number) => Known & { start: { position: number[]; yaw: number } }) | null;
  /** The feet each batch's worker locks its motions with (GenerateParams.feet): set while "Lock feet"
   *  is on and the clip's feet are known; null or absent: the motions come back as generated. */
  lockFeet?: Feet | null;
}

/**
 * The agents of a crowd: agent i is variant i of seed S; its length is drawn uniformly from
 * [min, max] seconds (a stream of its own, apart from the agents' noise) on a grid of `quantum`
 * seconds, at least minFrames. The drawn lengths are handed out in increasing order of i, so
 * agents of equal length are neighbours and share batches (a batch needs one length: a loop must
 * be sampled at exactly its own length), which costs less per agent than one agent per call
 * (measured: docs/benchmarks.md "## Crowd").
 */
export function planCrowd(s: CrowdSettings, model: Pick<QueueModel, 'frameTime' | 'minFrames'>, quantum = 0.5): AgentSpec[] {
  if (!(s.minSeconds > 0 && s.maxSeconds >= s.minSeconds)) {
    throw new Error(`length range is ${s.minSeconds} to ${s.maxSeconds} s, expected 0 < min <= max`);
  }
  const lengthSeed = sampleSeed(s.seed >>> 0, 0x4c454e); // "LEN": a stream apart from every agent's own
  const steps = Math.floor((s.maxSeconds - s.minSeconds) / quantum + 1e-9);
  const frames = Array.from({ length: s.count }, (_, i) => {
    const k = Math.min(steps, Math.floor((sampleSeed(lengthSeed, i) / 4294967296) * (steps + 1)));
    return Math.max(model.minFrames, Math.round((s.minSeconds + k * quantum) / model.frameTime));
  }).sort((a, b) => a - b);
  return frames.map((f, i) => ({ index: i, seed: s.seed >>> 0, variant: i, frames: f, steps: s.steps, loop: s.loop, closeness: s.closeness, takes: s.takes }));
}

/** Runs of consecutive specs that can share a batch (same seed, settings and length, consecutive variants), at most maxBatch long. */
export function batchSpecs(specs: AgentSpec[], maxBatch: number): AgentSpec[][] {
  const out: AgentSpec[][] = [];
  for (const s of specs) {
    const last = out[out.length - 1], p = last?.[last.length - 1];
    const fits = p && last.length < maxBatch && p.seed === s.seed && p.variant + 1 === s.variant && p.frames === s.frames &&
      p.steps === s.steps && p.loop === s.loop && p.closeness === s.closeness && (p.takes ?? 1) === (s.takes ?? 1);
    if (fits) last.push(s);
    else out.push([s]);
  }
  return out;
}

/** The sampler a batch of `steps` steps runs: the model's; a distilled student runs only its own
 *  count, so another count (the user raised Steps) runs DPM-Solver++(2M) on the model's network. */
export function modeFor(model: Pick<QueueModel, 'sampler' | 'studentSteps'>, steps: number): SamplerMode {
  return model.sampler === 'distilled' && steps !== model.studentSteps ? 'dpmpp2m' : model.sampler;
}

/** Takes a batch draws: its agents' (core/takes.ts), one when they walk a path (directed generation draws one). */
export function jobTakes(batch: AgentSpec[], model: Pick<QueueModel, 'walk'>): number {
  return model.walk ? 1 : batch[0].takes ?? 1;
}

/** The worker request for one batch: batch seed, SDEdit start and the clip windows (each take's
 *  from its own seed, take_seed(agent seed, j), as the batch's noise is take_seed(batch seed, j)). */
export function makeJob(batch: AgentSpec[], model: QueueModel): GenerateParams {
  const first = batch[0], B = batch.length, L = first.frames, C = model.channels, takes = jobTakes(batch, model);
  const job: GenerateParams = {
    batch: B, frames: L, steps: first.steps, mode: modeFor(model, first.steps), eta: model.eta, loop: first.loop,
    seed: (first.seed + Math.imul(first.variant, SAMPLE_MIX)) >>> 0, takes, // so its sample k is variant b0 + k
  };
  const t0 = closenessStep(first.closeness, model.diffusion.T);
  if (model.sampling) job.smoothing = smoothing_for(model.sampling, model.clip ? 1 - first.closeness : 1);
  if (t0 !== undefined) {
    if (!model.clip) throw new Error('closeness to the original needs the training clip (manifest.clip.features, clip.f32), which this model folder lacks');
    const x0 = new Float32Array(takes * B * C * L);
    for (let j = 0; j < takes; j++) {
      batch.forEach((s, b) => {
        const offset = clipOffset(sampleSeed(take_seed(s.seed, j), s.variant), model.clipFrames);
        clipWindow(model.clip!, C, model.clipFrames, L, offset, x0, (j * B + b) * C * L);
      });
    }
    job.startStep = t0;
    job.startX0 = x0;
  }
  if (model.walk) {
    const w = model.walk(L);
    job.known = tile_known(w, B);
    job.starts = batch.map(() => w.start);
  }
  if (model.lockFeet) job.feet = model.lockFeet;
  return job;
}

/** Cost of a batch in frame-steps. */
export function jobWork(batch: AgentSpec[], model: QueueModel): number {
  const s = batch[0];
  const steps = sampleTimesteps(model.diffusion, { steps: s.steps, mode: modeFor(model, s.steps), startStep: closenessStep(s.closeness, model.diffusion.T) }).length;
  return jobTakes(batch, model) * batch.length * (s.frames + (s.loop ? 2 * model.loopPad : 0)) * steps;
}

export type Runner = (job: GenerateParams, onStep: (done: number, total: number) => void) => Promise<PoseData[]>;

interface Queued {
  specs: AgentSpec[];
  work: number;
}

export interface QueueEvents {
  /** An agent's motion is ready. */
  agent(spec: AgentSpec, pose: PoseData): void;
  /** Overall progress: work done / all work queued since the queue was last idle. */
  progress(done: number, total: number): void;
  /** The queue ran dry (or was cancelled); error is set when a batch failed. */
  idle(error: unknown | null): void;
}

export class GenerationQueue {
  private queued: Queued[] = [];
  private doneWork = 0;
  private totalWork = 0;
  /** Work done so far inside each batch now running, by lane. */
  private partial: number[];
  /** Lanes now running. */
  private running = new Set<number>();
  private error: unknown = null;
  private generation = 0;

  /** maxBatch: agents per network call; parallel: batches run at once (one per worker of the
   *  runner's pool, runtime/pool.ts). Agents are handed over as their batch finishes, so with
   *  parallel > 1 they may arrive out of order. */
  constructor(private model: QueueModel, private runner: Runner, private events: QueueEvents, readonly maxBatch = 1,
    readonly parallel = 1) {
    this.partial = new Array(Math.max(1, parallel)).fill(0);
  }

  get busy(): boolean {
    return this.running.size > 0;
  }

  /** Queue agents at the back (a new crowd) or, with front, ahead of everything (a regeneration). */
  add(specs: AgentSpec[], front = false): void {
    const items = batchSpecs(specs, this.maxBatch).map((b) => ({ specs: b, work: jobWork(b, this.model) }));
    this.totalWork += items.reduce((s, q) => s + q.work, 0);
    if (front) this.queued.unshift(...items);
    else this.queued.push(...items);
    this.report();
    // Open every idle lane while there is work (pump marks its lane running before it awaits).
    for (let lane = 0; lane < this.partial.length && this.queued.length; lane++) {
      if (!this.running.has(lane)) void this.pump(lane);
    }
  }

  /** Drop everything queued; the running batches' results are ignored. The caller also cancels the worker. */
  clear(): void {
    this.queued = [];
    this.generation++;
    this.doneWork = 0;
    this.totalWork = 0;
    this.partial.fill(0);
  }

  private report(): void {
    this.events.progress(this.doneWork + this.partial.reduce((a, b) => a + b, 0), this.totalWork);
  }

  /** One lane: runs queued batches one after another until the queue is empty or a batch failed. */
  private async pump(lane: number): Promise<void> {
    this.running.add(lane);
    while (this.queued.length && this.error === null) {
      const item = this.queued.shift()!;
      const gen = this.generation;
      try {
        const poses = await this.runner(makeJob(item.specs, this.model), (done, total) => {
          if (gen !== this.generation) return;
          this.partial[lane] = (done / total) * item.work;
          this.report();
        });
        if (gen !== this.generation) continue;
        this.partial[lane] = 0;
        this.doneWork += item.work;
        item.specs.forEach((s, b) => this.events.agent(s, poses[b]));
        this.report();
      } catch (e) {
        if (gen !== this.generation) continue; // cleared while it ran: the failure is a cancel
        this.partial[lane] = 0;
        this.error = e;
        this.queued = [];
      }
    }
    this.running.delete(lane);
    if (this.running.size > 0) return;
    const error = this.error;
    this.error = null;
    this.doneWork = 0;
    this.totalWork = 0;
    this.partial.fill(0);
    this.events.idle(error);
  }
}

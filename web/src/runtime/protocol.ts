/**
 * Messages between a page (main thread) and THE sampling worker (worker.ts), one protocol for
 * every page: the single view asks for a batch of variations, the crowd for a batch of agents;
 * both are a GenerateParams.
 *
 * Every request carries an id; the worker answers with the same id. Arrays travel as
 * transferables (no copy). A generated motion comes back decoded: local translations
 * (F, J, 3) and rotations (F, J, 3, 3) as flat Float64Arrays, in the manifest's joint order,
 * the root starting at the origin with yaw 0.
 *
 * Seeds: sample b of a request with `seed` S is sampleSeed(S, b) (shared/DIFFUSION.md).
 */
import type { Cycle, Feet, Known, LocalPose, LockReport, SamplerMode } from '../core/index';

export type { SamplerMode };

export interface GenerateParams {
  /** Number of motions, sampled as one batch (B). */
  batch: number;
  /** Length of every motion, frames at manifest.frame_time (L). */
  frames: number;
  /** Respaced steps K (mode 'ddim'; an SDEdit start runs only the entries below startStep), or
   *  network calls (mode 'dpmpp2m', core/solver.ts); ignored by 'ancestral', which runs all T steps. */
  steps: number;
  /** The sampler (core/sampler.ts SamplerMode); 'distilled' runs the student network, whose steps are model.student.steps. */
  mode: SamplerMode;
  /** DDIM eta, 0 = deterministic given the starting noise. */
  eta: number;
  /** User seed (uint32); motion b uses sampleSeed(seed, b). */
  seed: number;
  /** Seamless loop: the network sees time as a circle (core/loop.ts), so the last frame flows
   *  into the first; the result carries each motion's cycle transform. */
  loop?: boolean;
  /** SDEdit start step t0 (0..T-1); absent: start from pure noise. */
  startStep?: number;
  /** Output smoothing sigma in frames (core/smoothing.ts smoothing_for the variety sampled at);
   *  absent: the manifest's sampling.smoothing. */
  smoothing?: number;
  /** SDEdit start: normalized clip windows (takes, B, C, L), take j's windows those of seed
   *  take_seed(seed, j) (core/takes.ts); required with startStep; transferred. */
  startX0?: Float32Array;
  /** Best of several takes (core/takes.ts): the batch is sampled `takes` times, take j with seed
   *  take_seed(seed, j), and each motion keeps its take that shows most of the training clip (the
   *  'reference' message's). Absent or 1: one take. Not with `known` (directed generation draws one). */
  takes?: number;
  /** Inpainting (core/inpaint.ts): known values and mask (B, C, L), normalized; transferred. After
   *  sampling and smoothing the fixed values are put back and the joins blended (core/joins.ts)
   *  before decoding. */
  known?: Known;
  /** Per motion, the root's start state to decode from (a path's first point and heading); absent:
   *  the origin with yaw 0. Not used by a seamless loop. */
  starts?: { position: number[]; yaw: number }[];
  /** "Lock feet" in the worker: the feet the page found in the training clip (core/contacts.ts
   *  findFeet, once per model); each motion then comes back with its feet locked too
   *  (PoseData.locked, core/footlock.ts lockWithFeet). Absent: the motions come back as generated. */
  feet?: Feet;
}

export type ToWorker =
  /** source/modelName: the manifest's and the model file's names, for messages. warmupMs: after
   *  loading, spend up to this long on warm-up network calls (0 = none). */
  | { type: 'load'; id: number; manifest: unknown; source: string; model: ArrayBuffer; modelName: string; threads: number; warmupMs: number;
      /** The few-step student network (manifest model.student), run by mode 'distilled'; absent: none. */
      student?: NetworkFile }
  | { type: 'generate'; id: number; params: GenerateParams }
  /** The training clip (a LocalPose at manifest.frame_time) that takes are compared with, after a
   *  'load'; null: none (requests of one take only). Answered 'done'. */
  | { type: 'reference'; id: number; pose: LocalPose | null }
  | { type: 'cancel'; id: number };

/** The bytes of an .onnx file and its name, for messages. */
export interface NetworkFile {
  bytes: ArrayBuffer;
  name: string;
}

export interface RuntimeInfo {
  backend: string;
  threads: number;
  crossOriginIsolated: boolean;
  inputNames: string[];
  outputNames: string[];
  /** Milliseconds to create the ONNX session. */
  loadMs: number;
}

/** One generated motion: a LocalPose ((F, J, 3) translations in file units, (F, J, 3, 3)
 *  row-major rotations) and, for a seamless loop, the root's transform from one repetition to
 *  the next (null for a motion that does not loop). */
export interface PoseData extends LocalPose {
  cycle: Cycle | null;
  /** The motion's normalized features (C, L) as decoded (after smoothing, fixed values put back):
   *  what a later edit keeps pieces of (always set by the worker). */
  features?: Float32Array;
  /** With several takes: which take was kept (0-based) and its coverage of the clip (-1: too short to score). */
  take?: number;
  coverage?: number;
  /** The motion with its feet locked (GenerateParams.feet): its rotations (F, J, 3, 3) and what locking did. */
  locked?: { rots: Float64Array; report: LockReport };
}

export interface GenerateTimings {
  /** Wall time of the sampling loop (all network calls and sampler arithmetic), ms. */
  sampleMs: number;
  /** The part of sampleMs spent inside session.run, ms. */
  netMs: number;
  /** Wall time of denormalize + decode of every motion, ms. */
  decodeMs: number;
  /** Wall time of locking the feet of every motion (GenerateParams.feet), ms; 0 without. */
  lockMs: number;
  /** Network evaluations made (one per step, whole batch at once), over all takes. */
  netCalls: number;
  /** Takes drawn per motion (GenerateParams.takes), and the time spent comparing them with the clip, ms. */
  takes: number;
  takesMs: number;
  /** With several takes: the mean coverage of the kept takes and of all takes (those long enough to score); else null. */
  coverage: { kept: number; all: number } | null;
}

export type FromWorker =
  | { type: 'loaded'; id: number; info: RuntimeInfo }
  | { type: 'done'; id: number }
  | { type: 'progress'; id: number; done: number; total: number; elapsedMs: number }
  | { type: 'result'; id: number; poses: PoseData[]; timings: GenerateTimings }
  /** requestedAt: steps done when the worker read the cancel message; stoppedAt: steps done when
   *  it stopped (0, 0 for a request cancelled while it still waited its turn). */
  | { type: 'cancelled'; id: number; requestedAt: number; stoppedAt: number; total: number }
  | { type: 'error'; id: number; message: string; problems: string[] };

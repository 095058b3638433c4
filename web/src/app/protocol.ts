/**
 * Messages between the page (main thread) and the sampling worker (worker.ts).
 *
 * Every request carries an id; the worker answers with the same id. Arrays travel as
 * transferables (no copy). A generated motion comes back decoded: local translations
 * (F, J, 3) and rotations (F, J, 3, 3) as flat Float64Arrays, in the manifest's joint order.
 */

export type SamplerMode = 'ddim' | 'ancestral';

export interface GenerateParams {
  /** Number of variations, sampled as one batch. */
  batch: number;
  /** Length of every variation, frames at manifest.frame_time. */
  frames: number;
  /** Respaced steps K (mode 'ddim'); ignored by 'ancestral', which runs all T steps. */
  steps: number;
  mode: SamplerMode;
  /** DDIM eta, 0 = deterministic given the starting noise. */
  eta: number;
  /** User seed (uint32); variation b uses sampleSeed(seed, b) as in shared/DIFFUSION.md. */
  seed: number;
  /** Seamless loop: the network sees time as a circle (web/src/crowd/loop.ts), so the last frame
   *  flows into the first. */
  loop?: boolean;
}

export type ToWorker =
  /** source/modelName: the manifest's and the model file's names, for messages. warmupMs: after
   *  loading, spend up to this long on warm-up network calls (0 = none). */
  | { type: 'load'; id: number; manifest: unknown; source: string; model: ArrayBuffer; modelName: string; threads: number; warmupMs: number }
  | { type: 'generate'; id: number; params: GenerateParams }
  | { type: 'cancel'; id: number };

export interface RuntimeInfo {
  backend: string;
  threads: number;
  crossOriginIsolated: boolean;
  inputNames: string[];
  outputNames: string[];
  /** Milliseconds to create the ONNX session. */
  loadMs: number;
}

export interface PoseData {
  frames: number;
  joints: number;
  /** (F, J, 3) local translations, file units. */
  trans: Float64Array;
  /** (F, J, 3, 3) local rotation matrices, row-major. */
  rots: Float64Array;
}

export interface GenerateTimings {
  /** Wall time of the sampling loop (all network calls and sampler arithmetic), ms. */
  sampleMs: number;
  /** The part of sampleMs spent inside session.run, ms. */
  netMs: number;
  /** Wall time of denormalize + decode of every variation, ms. */
  decodeMs: number;
  /** Network evaluations made (one per step, whole batch at once). */
  netCalls: number;
}

export type FromWorker =
  | { type: 'loaded'; id: number; info: RuntimeInfo }
  | { type: 'progress'; id: number; done: number; total: number; elapsedMs: number }
  | { type: 'result'; id: number; poses: PoseData[]; timings: GenerateTimings }
  /** requestedAt: steps done when the worker read the cancel message; stoppedAt: steps done when it stopped. */
  | { type: 'cancelled'; id: number; requestedAt: number; stoppedAt: number; total: number }
  | { type: 'error'; id: number; message: string; problems: string[] };

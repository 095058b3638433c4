/**
 * Messages between the crowd page and its sampling worker (worker.ts). The model is loaded the
 * same way as in the single view (web/src/app/protocol.ts 'load'); a crowd request is one batch
 * of agents that share a length and settings, and may start from the clip (SDEdit) and loop.
 *
 * Seeds: sample b of a request with `seed` S' is sampleSeed(S', b) (shared/DIFFUSION.md). The
 * queue sends S' = S + i0 * 0x9E3779B9 for agents i0 .. i0+B-1 of crowd seed S, so agent i is
 * always sampleSeed(S, i): the same motion as variation i of seed S in the single view (with the
 * same length and steps), however the crowd is batched.
 */
import type { RuntimeInfo } from '../app/protocol';
import type { Cycle } from './loop';

export type { RuntimeInfo };

export interface CrowdJob {
  /** Agents in this batch (B). */
  batch: number;
  /** Frames of every agent of the batch (L). */
  frames: number;
  /** Respaced DDIM steps K (the SDEdit start runs only the entries below t0). */
  steps: number;
  eta: number;
  /** Batch seed S'; sample b uses sampleSeed(S', b). */
  seed: number;
  /** Seamless loop: sample through loopNet and return each agent's cycle transform. */
  loop: boolean;
  /** SDEdit start step t0 (0..T-1); absent: start from pure noise. */
  startStep?: number;
  /** SDEdit start: normalized clip windows (B, C, L), required with startStep. */
  startX0?: Float32Array;
}

export interface CrowdPose {
  frames: number;
  joints: number;
  /** (F, J, 3) local translations, file units; the root starts at the origin with yaw 0. */
  trans: Float64Array;
  /** (F, J, 3, 3) local rotations, row-major. */
  rots: Float64Array;
  /** Per-cycle root transform of a looped motion; null for a motion that does not loop. */
  cycle: Cycle | null;
}

export interface CrowdTimings {
  /** Wall time of the sampling loop, ms. */
  sampleMs: number;
  /** Wall time of denormalize + decode, ms. */
  decodeMs: number;
  netCalls: number;
}

export type ToCrowdWorker =
  | { type: 'load'; id: number; manifest: unknown; source: string; model: ArrayBuffer; threads: number }
  | { type: 'generate'; id: number; job: CrowdJob }
  | { type: 'cancel'; id: number };

export type FromCrowdWorker =
  | { type: 'loaded'; id: number; info: RuntimeInfo }
  | { type: 'progress'; id: number; done: number; total: number }
  | { type: 'result'; id: number; poses: CrowdPose[]; timings: CrowdTimings }
  | { type: 'cancelled'; id: number }
  | { type: 'error'; id: number; message: string; problems: string[] };

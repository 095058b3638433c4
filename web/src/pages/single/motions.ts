/**
 * What the single view holds: the opened model (Loaded) and its variations (Variation), what a
 * test or benchmark reads back (AppState, window.__herd), and a motion locked ("Lock feet") with
 * the edit's fixed values put back.
 */
import { restore_fixed_rotations } from '../../core/index';
import type { FootLocker, LocalPose, Manifest } from '../../core/index';
import type { GenerateParams, GenerateTimings, PoseData, RuntimeInfo } from '../../runtime/protocol';
import type { PlaybackSnapshot } from '../../view/playback';
import type { Rig } from '../../view/rig';
import type { Actor } from '../../view/viewer';
import type { CharacterState } from './character';

export interface Loaded {
  manifest: Manifest;
  rig: Rig;
  info: RuntimeInfo;
  /** The training clip as drawn, with its pose; null when the folder has no clip. */
  clip: (Actor & { pose: LocalPose }) | null;
  /** The normalized training clip (C, clip_frames) that a variety below 1 starts from, or null. */
  clipFeatures: Float32Array | null;
  /** "Lock feet": each variation locked once, against the training clip (shared/FOOTLOCK.md). */
  feet: FootLocker;
}

export interface Variation {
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
  /** The last run's timings: the worker's, wallMs (click to the motions arriving) and pageLockMs (this
   *  page's locking of them afterwards, ms). */
  lastTimings: (GenerateTimings & { params: Omit<GenerateParams, 'startX0'>; wallMs: number; pageLockMs: number }) | null;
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
  /** The character shown on the motions (./character.ts), or null: none. */
  character(): CharacterState | null;
}

/** Locked once ("Lock feet"), then the fixed values win again: the joints whose rotations the
 *  edit fixed get them back on their fixed frames (shared/DIFFUSION.md, "After sampling"). */
export function lock<P extends LocalPose>(model: Loaded, raw: P, mask: Float32Array | null): { pose: P; report: ReturnType<FootLocker['lock']>['report'] } {
  const l = model.feet.lock(raw);
  if (!mask || l.pose === raw) return l;
  return { pose: { ...l.pose, rots: restore_fixed_rotations(model.manifest, raw, l.pose, mask).rots }, report: l.report };
}

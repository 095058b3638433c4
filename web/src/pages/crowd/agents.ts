/**
 * What the crowd page holds of each agent (Agent: its motion as generated and as drawn, its
 * placement), what the renderer draws of it (posed), and everything a test or benchmark reads
 * back (CrowdState, window.__crowd).
 */
import type { Cycle, LockReport } from '../../core/index';
import type { ExportAgent } from '../../export/crowd';
import type { PoseData, RuntimeInfo } from '../../runtime/protocol';
import type { PlaybackSnapshot } from '../../view/playback';
import type { PosedAgent } from '../../view/poser';
import type { RunTimes } from './runStats';

export interface Agent extends ExportAgent {
  cycle: Cycle | null;
  regenerations: number;
  /** The motion as generated; `pose` (drawn and exported) is it with its feet locked while "Lock feet" is on. */
  raw: PoseData;
  /** What locking its feet did; null until it is locked (only while "Lock feet" is on, once). */
  lock: LockReport | null;
}

/** What the renderer draws of an agent: every agent's clock starts at time 0 of the timeline. */
export const posed = (g: Agent): PosedAgent => ({ pose: g.pose, cycle: g.cycle, placement: g.placement, t0: 0 });

/** Everything a test or benchmark reads back (window.__crowd). */
export interface CrowdState {
  status: 'starting' | 'loading' | 'ready' | 'generating' | 'error';
  model: string | null;
  info: RuntimeInfo | null;
  /** The files read and those ignored, when the model came from dropped or picked files. */
  files: { used: string[]; ignored: string[] } | null;
  /** The character the agents can be drawn as (its file), null when the model has none or it could not be used. */
  character: string | null;
  /** Crowd size asked for, agents shown, overall progress 0..1. */
  count: number;
  shown: number;
  progress: number;
  selected: number | null;
  /** The WebGL renderer string (e.g. SwiftShader: software rendering). */
  glRenderer: string | null;
  /** The last finished crowd generation. */
  lastRun: { count: number; steps: number; seconds: number[]; wallMs: number; batches: number; netCalls: number;
    /** Where the run's time went (./runStats.ts). */
    times: RunTimes; loop: boolean; closeness: number; takes: number } | null;
  /** Mean frame interval and per-frame posing / draw-call cost over the frames since resetTiming(). */
  timing(): { frames: number; frameMs: number; poseMs: number; drawMs: number };
  resetTiming(): void;
  screenOf(i: number): [number, number] | null;
  rootOf(i: number): [number, number, number] | null;
  placements(): { index: number; a: number; b: number; heading: number; radius: number; ca: number; cb: number }[];
  /** The transport (null before a model is open). */
  transport(): PlaybackSnapshot | null;
  /** Camera position and orbit target, three.js world. */
  camera(): number[] | null;
  /** Agents hidden on the stage. */
  hidden(): number[];
  /** How many agents are drawn (and exported) with their feet locked now. */
  locked(): number;
  /** How many agents are drawn as bodies now (0 while the stage draws sticks). */
  bodiesShown(): number;
  /** Show n agents reusing the motions generated so far (cycling through them), newly placed: for rendering benchmarks. */
  replicate(n: number): void;
}

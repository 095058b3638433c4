/**
 * Best of several takes, a port of trainer/learn/takes.py: every motion is drawn `takes` times,
 * every take's coverage of the training clip is measured (GANimator's coverage,
 * trainer/motion/metrics.py coverage: the share of the clip's 1-s windows that the take
 * reproduces within 0.05 rest sizes), and of the contenders (the takes whose coverage is at least
 * NEAR times the motion's best take's) the one with the highest novelty is kept (GANimator's
 * global diversity, metrics.global_diversity: the patched nearest neighbour cost per frame of the
 * take's heading-free poses against the clip's, core/patched_nn.ts). Take j of a motion drawn with
 * seed S is drawn with seed take_seed(S, j) (take 0 is S itself); the lowest take wins a tie; a
 * motion shorter than the 1-s window keeps take 0 (coverage -1). Golden vectors: shared/vectors/takes.json.
 *
 * How a coverage is measured (as the Python): both motions at 30 fps (core/resample.ts), joint
 * then End Site positions divided by the skeleton's rest size; every 30-frame window moved so that
 * its first frame's root is at the origin horizontally, facing forward0, the heading being the yaw
 * of the root's local axis that stays most horizontal in the CLIP. A clip window is covered when
 * the RMS distance to some window of the take is below the threshold. Both motions' windows are
 * turned once (alignedWindows, within ALIGNED_BUDGET; else each as it is compared, the same doubles).
 * The sums stop as soon as they pass the threshold; a pair is first summed from the windows' last
 * frame back (windows drift apart towards their ends, so that sum passes the threshold sooner) and
 * only a pair it leaves under the threshold is decided by the sum in order; each clip window first
 * tries the take window after the one that covered its predecessor. These give the same answer as
 * the full search in a fraction of the time (docs/benchmarks.md "Judging takes").
 */
import type { LocalPose } from './features';
import { groundAxes } from './features';
import { restSize } from './contacts';
import { posePositions } from './fk';
import type { Skeleton } from './manifest';
import { resamplePose } from './resample';
import { SAMPLE_MIX, mix32 } from './rng';
import { patched_nn } from './patched_nn';
import { axis_angle_matrix } from './rotations';

export const TAKE_MIX = 0x85ebca6b;
/** The coverage's window (frames at METRIC_FPS) and threshold (rest sizes), metrics.score's. */
export const WINDOW = 30;
export const THRESHOLD = 0.05;
export const METRIC_FPS = 30;
/** A contender's coverage is at least NEAR x its motion's best take's (trainer/learn/takes.py NEAR). */
export const NEAR = 0.85;
/** The most takes the pages' Takes fields accept (each one more sampling of the whole batch). */
export const MAX_TAKES = 8;

/** The seed take j of a motion drawn with `seed` uses: seed for j = 0, else mix32(((seed XOR TAKE_MIX) + j * 0x9E3779B9) mod 2^32). */
export function take_seed(seed: number, j: number): number {
  if (j === 0) return seed >>> 0;
  return mix32((((seed ^ TAKE_MIX) >>> 0) + Math.imul(j, SAMPLE_MIX)) >>> 0);
}

/** A motion as the coverage sees it: positions (N, K, 3) in rest sizes at 30 fps, and per window start its root origin and inverse heading rotation. */
interface Track {
  frames: number;
  pos: Float64Array;
  origin: Float64Array; // (N, 3), the up component 0
  rinv: Float64Array; // (N, 9) row-major, rotation about up by -heading
}

/** The clip prepared once for every take's coverage. */
export interface CoverageReference {
  skeleton: Skeleton;
  up: 1 | 2;
  /** The root's local axis (0, 1, 2) whose heading is measured. */
  axis: number;
  track: Track;
  K: number;
  /** The clip's heading-free poses (frames, K, 3): what the takes' novelty is measured against. */
  poses: Float64Array;
  /** The most doubles the clip's aligned windows may take (ALIGNED_BUDGET; 0: none). */
  budget: number;
  /**
   * The clip's windows moved to the origin, facing forward0 ((windows, WINDOW, K, 3), alignedWindows):
   * made by the first coverage_of (clip_windows; undefined before it, so a model whose takes are never
   * judged pays nothing at load), null when they would pass `budget`.
   */
  windows?: Float64Array | null;
}

/** The most doubles a motion's aligned windows may take (32 MB): past it coverage_of turns each window as it compares it, with the same numbers, more slowly. */
export const ALIGNED_BUDGET = 4_000_000;

function atMetricFps(pose: LocalPose, frameTime: number): LocalPose {
  const fps = 1 / frameTime;
  return Math.abs(fps - METRIC_FPS) <= 1e-3 * METRIC_FPS ? pose : resamplePose(pose, frameTime, METRIC_FPS);
}

function track(skel: Skeleton, pose: LocalPose, up: 1 | 2, axis: number): Track {
  const F = pose.frames, J = pose.joints, K = J + skel.end_sites.length;
  const pos = posePositions(skel, pose, true);
  const size = restSize(skel);
  for (let i = 0; i < pos.length; i++) pos[i] /= size;
  const { forward, side } = groundAxes(up);
  const origin = new Float64Array(F * 3), rinv = new Float64Array(F * 9);
  for (let f = 0; f < F; f++) {
    const r = pose.rots, o = f * J * 9; // the root's rotation, row-major; its column `axis` is R e_axis
    let wf = 0, ws = 0;
    for (let c = 0; c < 3; c++) {
      const w = r[o + c * 3 + axis];
      wf += w * forward[c];
      ws += w * side[c];
    }
    axis_angle_matrix(up, -Math.atan2(ws, wf), rinv, f * 9);
    for (let c = 0; c < 3; c++) origin[f * 3 + c] = c === up ? 0 : pos[f * K * 3 + c];
  }
  return { frames: F, pos, origin, rinv };
}

/** The clip `pose` (frames at `frameTime` s) prepared for take_coverage; up: the manifest's features.up_axis; budget: for the clip's aligned windows, ALIGNED_BUDGET (0: none). */
export function coverage_reference(skeleton: Skeleton, pose: LocalPose, frameTime: number, up: 1 | 2, budget = ALIGNED_BUDGET): CoverageReference {
  const p = atMetricFps(pose, frameTime);
  const tilt = [0, 0, 0];
  for (let f = 0; f < p.frames; f++) for (let k = 0; k < 3; k++) tilt[k] += Math.abs(p.rots[f * p.joints * 9 + up * 3 + k]);
  let axis = 0;
  for (let k = 1; k < 3; k++) if (tilt[k] < tilt[axis]) axis = k;
  const t = track(skeleton, p, up, axis), K = p.joints + skeleton.end_sites.length;
  return { skeleton, up, axis, track: t, K, poses: headingFree(t, K), budget };
}

/**
 * Every WINDOW-frame window of a track moved so that its first frame's root is at the origin,
 * facing forward0: (windows, WINDOW, K, 3), each value the expression windowDistance computes for
 * it (so distances from these are the same doubles); null when it would take more than `budget` doubles.
 */
function alignedWindows(t: Track, K: number, budget: number): Float64Array | null {
  const N = t.frames - WINDOW + 1, n = WINDOW * K * 3;
  if (N < 1 || N * n > budget) return null;
  const out = new Float64Array(N * n), { pos, origin, rinv } = t;
  for (let i = 0; i < N; i++) {
    const ri = i * 9, o = i * 3;
    let q = i * n;
    for (let m = 0; m < WINDOW; m++) {
      for (let k = 0, p = (i + m) * K * 3; k < K; k++, p += 3) {
        const x = pos[p] - origin[o], y = pos[p + 1] - origin[o + 1], z = pos[p + 2] - origin[o + 2];
        for (let r = 0; r < 3; r++) out[q++] = rinv[ri + r * 3] * x + rinv[ri + r * 3 + 1] * y + rinv[ri + r * 3 + 2] * z;
      }
    }
  }
  return out;
}

/** The clip's aligned windows (ref.windows), turned on the first call and kept; null past ref.budget. */
export function clip_windows(ref: CoverageReference): Float64Array | null {
  if (ref.windows === undefined) ref.windows = alignedWindows(ref.track, ref.K, ref.budget);
  return ref.windows;
}

/** windowDistance on aligned windows: the same squared distance, summed in the same order, stopping after the frame that reaches `limit`. */
function alignedDistance(a: Float64Array, i: number, b: Float64Array, g: number, K: number, limit: number): number {
  const n = WINDOW * K * 3, frame = K * 3;
  let sum = 0;
  for (let m = 0, p = i * n, q = g * n; m < WINDOW; m++) {
    for (let c = 0; c < frame; c++, p++, q++) {
      const d = a[p] - b[q];
      sum += d * d;
    }
    if (sum >= limit) return sum;
  }
  return sum;
}

/** Past this x the limit, a partial sum rules a pair out whatever the rounding of its full sum in order (every term is a square). */
const GUARD = 1 + 1e-9;

/** alignedDistance summed from the last frame back, stopping after the frame that reaches `limit`: the full sum but for rounding (well within GUARD), which passes the threshold sooner (windows drift apart towards their ends). */
function backwardDistance(a: Float64Array, i: number, b: Float64Array, g: number, K: number, limit: number): number {
  const n = WINDOW * K * 3, frame = K * 3, f4 = frame - (frame % 4);
  let sum = 0;
  for (let m = WINDOW - 1; m >= 0; m--) {
    // Four sums side by side (their order does not matter here: a bound, compared with GUARD's margin).
    let s0 = 0, s1 = 0, s2 = 0, s3 = 0, c = 0;
    const p = i * n + m * frame, q = g * n + m * frame;
    for (; c < f4; c += 4) {
      const d0 = a[p + c] - b[q + c], d1 = a[p + c + 1] - b[q + c + 1], d2 = a[p + c + 2] - b[q + c + 2], d3 = a[p + c + 3] - b[q + c + 3];
      s0 += d0 * d0; s1 += d1 * d1; s2 += d2 * d2; s3 += d3 * d3;
    }
    for (; c < frame; c++) {
      const d = a[p + c] - b[q + c];
      s0 += d * d;
    }
    sum += (s0 + s1) + (s2 + s3);
    if (sum >= limit) return sum;
  }
  return sum;
}

/** Per frame, every point relative to the root, turned by minus that frame's heading (metrics.heading_free_poses): (frames, K, 3). */
function headingFree(t: Track, K: number): Float64Array {
  const out = new Float64Array(t.frames * K * 3), { pos, rinv } = t;
  for (let f = 0; f < t.frames; f++) {
    const o = f * K * 3, r = f * 9;
    for (let k = 0; k < K; k++) {
      const x = pos[o + k * 3] - pos[o], y = pos[o + k * 3 + 1] - pos[o + 1], z = pos[o + k * 3 + 2] - pos[o + 2];
      for (let c = 0; c < 3; c++) out[o + k * 3 + c] = rinv[r + c * 3] * x + rinv[r + c * 3 + 1] * y + rinv[r + c * 3 + 2] * z;
    }
  }
  return out;
}

/** Squared distance of clip window i and take window g (the first frame's root at the origin, facing forward0), summed until it reaches `limit`. */
function windowDistance(a: Track, i: number, b: Track, g: number, K: number, limit: number): number {
  const ra = a.rinv, rb = b.rinv, oa = a.origin, ob = b.origin, pa = a.pos, pb = b.pos;
  const ia = i * 9, ib = g * 9;
  let sum = 0;
  for (let m = 0; m < WINDOW; m++) {
    let p = (i + m) * K * 3, q = (g + m) * K * 3;
    for (let k = 0; k < K; k++, p += 3, q += 3) {
      const ax = pa[p] - oa[i * 3], ay = pa[p + 1] - oa[i * 3 + 1], az = pa[p + 2] - oa[i * 3 + 2];
      const bx = pb[q] - ob[g * 3], by = pb[q + 1] - ob[g * 3 + 1], bz = pb[q + 2] - ob[g * 3 + 2];
      for (let r = 0; r < 3; r++) {
        const d = (ra[ia + r * 3] * ax + ra[ia + r * 3 + 1] * ay + ra[ia + r * 3 + 2] * az)
          - (rb[ib + r * 3] * bx + rb[ib + r * 3 + 1] * by + rb[ib + r * 3 + 2] * bz);
        sum += d * d;
      }
    }
    if (sum >= limit) return sum;
  }
  return sum;
}

/** A take made ready for both measures once: resampled to 30 fps and FK'd to rest-size positions with its headings; null when the take or the clip is shorter than the 1-s window. */
export interface PreparedTake {
  track: Track;
}

/** The take `pose` (frames at `frameTime` s) prepared for coverage_of and novelty_of, or null when it (or the clip) is shorter than the 1-s window at 30 fps. */
export function prepare_take(ref: CoverageReference, pose: LocalPose, frameTime: number): PreparedTake | null {
  const p = atMetricFps(pose, frameTime);
  if (p.joints !== ref.skeleton.names.length) throw new Error(`takes: a take of ${p.joints} joints for a clip of ${ref.skeleton.names.length}`);
  if (p.frames < WINDOW || ref.track.frames < WINDOW) return null;
  return { track: track(ref.skeleton, p, ref.up, ref.axis) };
}

/** A prepared take's coverage of the clip in [0, 1], or -1 for null (too short to score); budget: for the take's aligned windows, the clip's by default (0: turn each window as it is compared). */
export function coverage_of(ref: CoverageReference, take: PreparedTake | null, budget = ref.budget): number {
  if (!take) return -1;
  const a = ref.track, b = take.track, Na = a.frames - WINDOW + 1, Nb = b.frames - WINDOW + 1;
  const limit = THRESHOLD * THRESHOLD * WINDOW * ref.K;
  // Both motions' windows turned once where they fit the budget (a few times faster), else each as it is compared.
  const wa = clip_windows(ref), wb = wa && alignedWindows(b, ref.K, budget), guard = limit * GUARD;
  const near = wa && wb
    ? (i: number, g: number) => backwardDistance(wa, i, wb, g, ref.K, guard) < guard && alignedDistance(wa, i, wb, g, ref.K, limit) < limit
    : (i: number, g: number) => windowDistance(a, i, b, g, ref.K, limit) < limit;
  let covered = 0, last = -1;
  for (let i = 0; i < Na; i++) {
    let hit = -1;
    if (last >= 0 && last + 1 < Nb && near(i, last + 1)) hit = last + 1;
    for (let g = 0; g < Nb && hit < 0; g++) if (near(i, g)) hit = g;
    if (hit >= 0) covered++;
    last = hit;
  }
  return covered / Na;
}

/** A prepared take's novelty against the clip (global diversity, rest sizes; 0 = the clip's poses in the clip's order), or -1 for null (too short to score). */
export function novelty_of(ref: CoverageReference, take: PreparedTake | null): number {
  if (!take) return -1;
  const L = take.track.frames, Lt = ref.track.frames, K = ref.K;
  const a = headingFree(take.track, K), b = ref.poses, n = K * 3;
  const cost = new Float64Array(L * Lt);
  // Four clip frames at a time, each with its own sum in the same order as one at a time (the same
  // doubles): four independent additions per step instead of one chain waiting on the last.
  const J4 = Lt - (Lt % 4);
  for (let i = 0; i < L; i++) {
    const p0 = i * n, row = i * Lt;
    for (let j = 0; j < J4; j += 4) {
      let s0 = 0, s1 = 0, s2 = 0, s3 = 0;
      for (let c = 0, q = j * n; c < n; c++, q++) {
        const x = a[p0 + c];
        const d0 = x - b[q], d1 = x - b[q + n], d2 = x - b[q + 2 * n], d3 = x - b[q + 3 * n];
        s0 += d0 * d0; s1 += d1 * d1; s2 += d2 * d2; s3 += d3 * d3;
      }
      cost[row + j] = Math.sqrt(s0 / K); cost[row + j + 1] = Math.sqrt(s1 / K);
      cost[row + j + 2] = Math.sqrt(s2 / K); cost[row + j + 3] = Math.sqrt(s3 / K);
    }
    for (let j = J4; j < Lt; j++) {
      let sum = 0;
      for (let c = 0, q0 = j * n; c < n; c++) {
        const d = a[p0 + c] - b[q0 + c];
        sum += d * d;
      }
      cost[row + j] = Math.sqrt(sum / K);
    }
  }
  return patched_nn(cost, L, Lt, WINDOW);
}

/** The take's coverage of the clip in [0, 1], or -1 when the take or the clip is shorter than the 1-s window at 30 fps. */
export function take_coverage(ref: CoverageReference, pose: LocalPose, frameTime: number): number {
  return coverage_of(ref, prepare_take(ref, pose, frameTime));
}

/** The take's novelty against the clip (global diversity, rest sizes), or -1 when the take or the clip is shorter than the 1-s window at 30 fps. */
export function take_novelty(ref: CoverageReference, pose: LocalPose, frameTime: number): number {
  return novelty_of(ref, prepare_take(ref, pose, frameTime));
}

/** cover[take][motion] -> the takes whose coverage is at least `near` x their motion's best take's; none for a motion no take of which could be scored. */
export function contenders(cover: number[][], near = NEAR): boolean[][] {
  const n = cover[0]?.length ?? 0;
  const best = Array.from({ length: n }, (_, b) => Math.max(...cover.map((row) => row[b])));
  return cover.map((row) => row.map((c, b) => best[b] >= 0 && c >= 0 && c >= near * best[b]));
}

/** The kept take of every motion from cover and novelty [take][motion]: among the contenders the highest novelty, the lowest take on a tie, take 0 when none could be scored. Only the contenders' novelty is read. */
export function kept_takes(cover: number[][], novelty: number[][], near = NEAR): number[] {
  const ok = contenders(cover, near);
  const n = cover[0]?.length ?? 0;
  return Array.from({ length: n }, (_, b) => {
    let keep = -1;
    for (let j = 0; j < cover.length; j++) if (ok[j][b] && (keep < 0 || novelty[j][b] > novelty[keep][b])) keep = j;
    return Math.max(keep, 0);
  });
}

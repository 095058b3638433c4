/**
 * A pose resampled to another frame rate, a port of trainer/motion/resample.py on local transforms:
 * slerp for rotations, linear for translations.
 *
 * The motion keeps its duration: F frames at frame time ft span D = (F - 1) ft seconds (first to
 * last frame); the result has N = round(D fps) + 1 frames at times k / fps, k = 0..N-1. A time past
 * the last input frame (at most half an output frame) holds the last pose: nothing is
 * extrapolated. Times within 1e-9 frames of a whole input frame are that frame, whose rotations
 * are then copied exactly (no quaternion round trip).
 *
 * Rotations: each joint's local rotation as a unit quaternion (w, x, y, z) (core rotations.ts),
 * the shorter of q and -q toward the next frame, slerped; translations a + u (b - a), so a
 * constant translation stays exactly constant.
 */
import type { LocalPose } from './features';
import { matrix_to_quat, quat_to_matrix } from './rotations';

/** No export needs more frames than this; a larger count is a mistake (an fps of 1e9), not a motion. */
export const MAX_RESAMPLED_FRAMES = 10_000_000;

/** Output times (N,) in input frames, k / fps / frameTime, clipped to the last input frame F - 1. */
export function resampleTimes(frames: number, frameTime: number, fps: number): Float64Array {
  if (!(Number.isFinite(fps) && fps > 0)) throw new Error(`fps must be a positive number, got ${fps}`);
  if (!(Number.isFinite(frameTime) && frameTime > 0)) throw new Error(`frame time must be a positive number of seconds, got ${frameTime}`);
  if (!(Number.isInteger(frames) && frames >= 1)) throw new Error(`a motion has at least one frame, got ${frames}`);
  const n = Math.round((frames - 1) * frameTime * fps) + 1;
  if (n > MAX_RESAMPLED_FRAMES) throw new Error(`resampling to ${fps} fps would make ${n} frames; at most ${MAX_RESAMPLED_FRAMES} are allowed`);
  const out = new Float64Array(n);
  for (let k = 0; k < n; k++) {
    let s = k / (fps * frameTime);
    const whole = Math.round(s);
    if (Math.abs(s - whole) < 1e-9) s = whole;
    out[k] = Math.min(s, frames - 1);
  }
  return out;
}

/**
 * Slerp of unit quaternions (w, x, y, z) a at A[ia..ia+4) and b at B[ib..ib+4), by u in [0, 1],
 * along the shorter arc (b is negated when a . b < 0), into out[o..o+4), unit length.
 */
export function quatSlerp(A: ArrayLike<number>, ia: number, B: ArrayLike<number>, ib: number, u: number, out: Float64Array, o: number): void {
  let dot = 0;
  for (let c = 0; c < 4; c++) dot += A[ia + c] * B[ib + c];
  const sign = dot < 0 ? -1 : 1;
  dot = Math.min(1, Math.abs(dot));
  let wa: number, wb: number;
  if (dot > 1 - 1e-12) {
    wa = 1 - u; wb = u; // nearly equal: linear, normalized below
  } else {
    const th = Math.acos(dot), s = Math.sin(th);
    wa = Math.sin((1 - u) * th) / s;
    wb = Math.sin(u * th) / s;
  }
  let n = 0;
  for (let c = 0; c < 4; c++) {
    const v = wa * A[ia + c] + sign * wb * B[ib + c];
    out[o + c] = v;
    n += v * v;
  }
  n = Math.sqrt(n);
  for (let c = 0; c < 4; c++) out[o + c] /= n;
}

/** `pose` (frames at `frameTime` seconds) resampled to `fps` frames per second (see the file comment). */
export function resamplePose(pose: LocalPose, frameTime: number, fps: number): LocalPose {
  const F = pose.frames, J = pose.joints;
  const src = resampleTimes(F, frameTime, fps), N = src.length;
  const trans = new Float64Array(N * J * 3), rots = new Float64Array(N * J * 9);
  const quats = matrix_to_quat(pose.rots); // (F, J, 4)
  const q = new Float64Array(4);
  for (let k = 0; k < N; k++) {
    const i0 = Math.min(Math.floor(src[k]), Math.max(F - 2, 0)), i1 = Math.min(i0 + 1, F - 1);
    const u = src[k] - i0;
    for (let j = 0; j < J; j++) {
      const a = (i0 * J + j) * 3, b = (i1 * J + j) * 3, o = (k * J + j) * 3;
      for (let c = 0; c < 3; c++) trans[o + c] = pose.trans[a + c] + u * (pose.trans[b + c] - pose.trans[a + c]);
      const r = (k * J + j) * 9;
      if (u === 0 || u === 1) {
        const from = ((u === 0 ? i0 : i1) * J + j) * 9;
        rots.set(pose.rots.subarray(from, from + 9), r);
      } else {
        quatSlerp(quats, (i0 * J + j) * 4, quats, (i1 * J + j) * 4, u, q, 0);
        quat_to_matrix(q, rots.subarray(r, r + 9));
      }
    }
  }
  return { frames: N, joints: J, trans, rots };
}

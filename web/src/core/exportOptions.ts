/**
 * Export options shared by the BVH and GLB downloads: the frame rate (the motion's own, or 24, 30
 * or 60 fps, resampled by core resample.ts with slerped rotations) and "in place" (the root's
 * travel on the ground removed, its heading kept or held at frame 0's). The unit is always the
 * clip's: nothing is scaled. Pure: a pose in, a new pose and its frame time out.
 *
 * In place, on the exported frames: the root's two ground coordinates (core ground.ts) are
 * frame 0's at every frame; its height and every other joint's local transform are unchanged, so
 * each joint's position relative to the root is unchanged. With `heading: 'remove'` the root's
 * rotation R_f also loses its turn about the up axis since frame 0: R_f <- R_up(theta_0 -
 * theta_f) R_f, theta the heading of shared/FEATURES.md (theta = atan2(w . side, w . forward0),
 * w = R_root heading_axis), so the body faces frame 0's way throughout and positions relative to
 * the root are those of the motion turned by theta_0 - theta_f about the up axis.
 */
import { groundAxes, type LocalPose } from './features';
import { groundIndices } from './ground';
import { axis_angle_matrix, matmul3 } from './rotations';
import { resamplePose } from './resample';

/** The frame rates offered besides the motion's own. */
export const EXPORT_FPS = [24, 30, 60] as const;

export interface ExportOptions {
  /** 'clip': the motion's own frame time; else frames per second. */
  fps: 'clip' | number;
  /** Remove the root's travel on the ground. */
  inPlace: boolean;
  /** With inPlace: keep the root's turning, or hold frame 0's heading. */
  heading: 'keep' | 'remove';
}

export const DEFAULT_EXPORT: ExportOptions = { fps: 'clip', inPlace: false, heading: 'keep' };

/** What the options need to know of the skeleton: its up axis (1 Y, 2 Z) and the root's heading axis (3). */
export interface ExportFrame {
  upAxis: 1 | 2;
  headingAxis: ArrayLike<number>;
}

/** Heading in radians of the root rotation at R[r..r+9) (shared/FEATURES.md), 0 facing forward0. */
export function headingAngle(R: ArrayLike<number>, r: number, headingAxis: ArrayLike<number>, up: 1 | 2): number {
  const { forward, side } = groundAxes(up);
  const w = [0, 0, 0];
  for (let i = 0; i < 3; i++) w[i] = R[r + i * 3] * headingAxis[0] + R[r + i * 3 + 1] * headingAxis[1] + R[r + i * 3 + 2] * headingAxis[2];
  return Math.atan2(w[0] * side[0] + w[1] * side[1] + w[2] * side[2], w[0] * forward[0] + w[1] * forward[1] + w[2] * forward[2]);
}

/** A copy of `pose` in place (see the file comment): ground travel removed, heading kept or held. */
export function inPlacePose(pose: LocalPose, frame: ExportFrame, heading: ExportOptions['heading']): LocalPose {
  const J = pose.joints, trans = pose.trans.slice(), rots = pose.rots.slice();
  const [ia, ib] = groundIndices(frame.upAxis);
  const a0 = trans[ia], b0 = trans[ib];
  const theta0 = headingAngle(rots, 0, frame.headingAxis, frame.upAxis);
  const Q = new Float64Array(9), tmp = new Float64Array(9);
  for (let f = 0; f < pose.frames; f++) {
    const t = f * J * 3, r = f * J * 9;
    trans[t + ia] = a0;
    trans[t + ib] = b0;
    if (heading === 'remove') {
      // R_up(phi) turns forward0 toward side by phi (FEATURES.md), the sense headingAngle measures.
      axis_angle_matrix(frame.upAxis, theta0 - headingAngle(rots, r, frame.headingAxis, frame.upAxis), Q);
      matmul3(Q, 0, rots, r, tmp, 0);
      rots.set(tmp, r);
    }
  }
  return { frames: pose.frames, joints: J, trans, rots };
}

/** Seconds per exported frame: the motion's own `frameTime` for 'clip', else 1 / fps. */
export function exportFrameTime(opts: ExportOptions, frameTime: number): number {
  return opts.fps === 'clip' ? frameTime : 1 / opts.fps;
}

/**
 * The pose to write for `opts`: resampled first (when the rate changes), then put in place.
 * `frameTime` is the input's seconds per frame; the result's is exportFrameTime(opts, frameTime).
 */
export function applyExportOptions(pose: LocalPose, frameTime: number, frame: ExportFrame, opts: ExportOptions): { pose: LocalPose; frameTime: number } {
  const ft = exportFrameTime(opts, frameTime);
  let out = opts.fps === 'clip' || Math.abs(ft - frameTime) < 1e-12 ? pose : resamplePose(pose, frameTime, opts.fps);
  if (opts.inPlace) out = inPlacePose(out, frame, opts.heading);
  return { pose: out, frameTime: ft };
}

/** "30fps_inplace" style tag for file names; '' for the defaults. */
export function exportTag(opts: ExportOptions): string {
  const parts: string[] = [];
  if (opts.fps !== 'clip') parts.push(`${opts.fps}fps`);
  if (opts.inPlace) parts.push(opts.heading === 'remove' ? 'inplace_fixed' : 'inplace');
  return parts.join('_');
}

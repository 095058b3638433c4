/**
 * Between BVH channel values and local transforms, a port of trainer/motion/motion.py local_transforms
 * and from_local_transforms. A joint's local translation is its OFFSET except for the axes it has
 * position channels for; rotation channels give R = R_a0 R_a1 R_a2 in channel order (degrees).
 */
import type { LocalPose } from './features';
import { rotationOrder } from './features';
import type { Skeleton } from './manifest';
import { euler_to_matrix, matrix_to_euler_continuous } from './rotations';

/** Local translations and rotations from channel values (F, channels), as trainer/motion/motion.py local_transforms. */
export function localPoseFromBvh(skeleton: Skeleton, data: ArrayLike<number>, frames: number): LocalPose {
  const J = skeleton.names.length;
  const nchan = skeleton.channels.reduce((s, c) => s + c.length, 0);
  if (data.length < frames * nchan) throw new Error(`motion data has ${data.length} values, expected frames * channels = ${frames} * ${nchan}`);
  const trans = new Float64Array(frames * J * 3), rots = new Float64Array(frames * J * 9);
  const ang = new Float64Array(frames * 3), mats = new Float64Array(frames * 9);
  let start = 0;
  for (let j = 0; j < J; j++) {
    const chans = skeleton.channels[j], off = skeleton.offsets[j];
    const order = rotationOrder(skeleton, j);
    // Per channel: the translation axis it sets (0..2), or -1 - (its index among the rotations).
    const role: number[] = [];
    let nr = 0;
    for (const c of chans) role.push(c.endsWith('position') ? 'XYZ'.indexOf(c[0]) : -1 - nr++);
    for (let f = 0; f < frames; f++) {
      const o = (f * J + j) * 3, d = f * nchan + start;
      trans[o] = off[0]; trans[o + 1] = off[1]; trans[o + 2] = off[2];
      for (let k = 0; k < role.length; k++) {
        if (role[k] >= 0) trans[o + role[k]] = data[d + k];
        else ang[f * 3 - 1 - role[k]] = data[d + k];
      }
    }
    if (order) {
      euler_to_matrix(ang, order, mats);
      for (let f = 0; f < frames; f++) rots.set(mats.subarray(f * 9, f * 9 + 9), (f * J + j) * 9);
    } else {
      for (let f = 0; f < frames; f++) { const r = (f * J + j) * 9; rots[r] = 1; rots[r + 4] = 1; rots[r + 8] = 1; }
    }
    start += chans.length;
  }
  return { frames, joints: J, trans, rots };
}

/** Channel values (F, channels) with Euler angles continuous over time, as trainer/motion/motion.py from_local_transforms. */
export function channelsFromPose(skeleton: Skeleton, pose: LocalPose): Float64Array {
  const J = skeleton.names.length, F = pose.frames;
  if (pose.joints !== J) throw new Error(`the pose has ${pose.joints} joints, the skeleton ${J}`);
  const nchan = skeleton.channels.reduce((s, c) => s + c.length, 0);
  const data = new Float64Array(F * nchan);
  const mats = new Float64Array(F * 9), eul = new Float64Array(F * 3);
  let start = 0;
  for (let j = 0; j < J; j++) {
    const chans = skeleton.channels[j], order = rotationOrder(skeleton, j);
    if (order) {
      for (let f = 0; f < F; f++) mats.set(pose.rots.subarray((f * J + j) * 9, (f * J + j) * 9 + 9), f * 9);
      matrix_to_euler_continuous(mats, order, undefined, eul);
    }
    for (let f = 0; f < F; f++) {
      let r = 0;
      chans.forEach((c, k) => {
        data[f * nchan + start + k] = c.endsWith('position') ? pose.trans[(f * J + j) * 3 + 'XYZ'.indexOf(c[0])] : eul[f * 3 + r++];
      });
    }
    start += chans.length;
  }
  return data;
}

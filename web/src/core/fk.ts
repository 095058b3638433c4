/**
 * Forward kinematics on flat arrays, a port of trainer/motion/fk.py.
 *
 * G[j] = G[parent] R[j];  P[j] = P[parent] + G[parent] t[j], with t the local translation. End
 * Sites hang off their joint: P_end = P[j] + G[j] end_offset. Positions are (.., 3), rotations
 * (.., 3, 3) row-major; parents[j] < j, -1 for the root.
 */
import type { LocalPose } from './features';
import type { Skeleton } from './manifest';

/**
 * Global positions (J, 3) and rotations (J, 3, 3) of frame f of `pose`, written into outPos at
 * posOffset and outRot at rotOffset. Allocates nothing (the crowd view calls it per agent per
 * frame).
 */
export function fkFrame(parents: ArrayLike<number>, pose: LocalPose, f: number, outPos: Float64Array | Float32Array,
  outRot: Float64Array | Float32Array, posOffset = 0, rotOffset = 0): void {
  const J = pose.joints, T = pose.trans, R = pose.rots;
  const tb = f * J * 3, rb = f * J * 9;
  for (let j = 0; j < J; j++) {
    const p = parents[j];
    const ti = tb + j * 3, ri = rb + j * 9, po = posOffset + j * 3, ro = rotOffset + j * 9;
    if (p < 0) {
      for (let k = 0; k < 3; k++) outPos[po + k] = T[ti + k];
      for (let k = 0; k < 9; k++) outRot[ro + k] = R[ri + k];
      continue;
    }
    const pp = posOffset + p * 3, pr = rotOffset + p * 9;
    const t0 = T[ti], t1 = T[ti + 1], t2 = T[ti + 2];
    for (let r = 0; r < 3; r++) {
      const g0 = outRot[pr + r * 3], g1 = outRot[pr + r * 3 + 1], g2 = outRot[pr + r * 3 + 2];
      outPos[po + r] = outPos[pp + r] + g0 * t0 + g1 * t1 + g2 * t2;
      outRot[ro + r * 3] = g0 * R[ri] + g1 * R[ri + 3] + g2 * R[ri + 6];
      outRot[ro + r * 3 + 1] = g0 * R[ri + 1] + g1 * R[ri + 4] + g2 * R[ri + 7];
      outRot[ro + r * 3 + 2] = g0 * R[ri + 2] + g1 * R[ri + 5] + g2 * R[ri + 8];
    }
  }
}

/** FK of every frame: pos (F, J, 3) and glob (F, J, 3, 3). */
export function fk(parents: ArrayLike<number>, pose: LocalPose, outPos?: Float64Array, outRot?: Float64Array): { pos: Float64Array; glob: Float64Array } {
  const F = pose.frames, J = pose.joints;
  if (parents.length !== J) throw new Error(`fk: ${parents.length} parents for a pose of ${J} joints`);
  const pos = outPos ?? new Float64Array(F * J * 3), glob = outRot ?? new Float64Array(F * J * 9);
  for (let f = 0; f < F; f++) fkFrame(parents, pose, f, pos, glob, f * J * 3, f * J * 9);
  return { pos, glob };
}

/**
 * End Site positions (F, E, 3), in the order of skeleton.end_sites (joint order, as the trainer
 * writes them), from the global pos (F, J, 3) and glob (F, J, 3, 3) of fk().
 */
export function endSitePositions(endSites: Skeleton['end_sites'], pos: ArrayLike<number>, glob: ArrayLike<number>,
  frames: number, joints: number, out?: Float64Array | Float32Array): Float64Array | Float32Array {
  const E = endSites.length;
  const o = out ?? new Float64Array(frames * E * 3);
  for (let f = 0; f < frames; f++) endSitesFrame(endSites, pos, glob, o, f * joints * 3, f * joints * 9, f * E * 3);
  return o;
}

/** End Sites (E, 3) of one frame whose pos/glob start at posOffset/rotOffset; writes out at outOffset. Allocates nothing. */
export function endSitesFrame(endSites: Skeleton['end_sites'], pos: ArrayLike<number>, glob: ArrayLike<number>,
  out: Float64Array | Float32Array, posOffset = 0, rotOffset = 0, outOffset = 0): void {
  for (let e = 0; e < endSites.length; e++) {
    const { parent: j, offset: v } = endSites[e];
    const p = posOffset + j * 3, g = rotOffset + j * 9, o = outOffset + e * 3;
    for (let r = 0; r < 3; r++) {
      out[o + r] = pos[p + r] + glob[g + r * 3] * v[0] + glob[g + r * 3 + 1] * v[1] + glob[g + r * 3 + 2] * v[2];
    }
  }
}

/** FK of a whole pose: (F, J, 3), or (F, J + E, 3) with the End Sites appended per frame (trainer/motion/fk.py motion_positions). */
export function posePositions(skeleton: Skeleton, pose: LocalPose, endSites = true): Float64Array {
  const { pos, glob } = fk(skeleton.parents, pose);
  if (!endSites) return pos;
  const F = pose.frames, J = pose.joints, E = skeleton.end_sites.length;
  const out = new Float64Array(F * (J + E) * 3);
  for (let f = 0; f < F; f++) {
    out.set(pos.subarray(f * J * 3, (f + 1) * J * 3), f * (J + E) * 3);
    endSitesFrame(skeleton.end_sites, pos, glob, out, f * J * 3, f * J * 9, (f * (J + E) + J) * 3);
  }
  return out;
}

/**
 * What the viewer needs to draw one skeleton, taken from the manifest (never from a BVH loader's
 * bone order or names): the points to draw (J joints, then E End Sites), the bone segments
 * between them, the skeleton's size, up axis, ground height and frame time.
 */
import { endSitePositions, fk } from '../core/index';
import type { LocalPose, Manifest } from '../core/index';

export interface Rig {
  parents: number[];
  joints: number;
  /** J + E: joints then End Sites. */
  points: number;
  /** [from point, to point]: joint -> child joint, joint -> its End Site. */
  segments: [number, number][];
  /** Rest-pose bounding-box diagonal, file units (1 for a single point). */
  size: number;
  upAxis: 1 | 2;
  groundHeight: number;
  frameTime: number;
  endSites: Manifest['skeleton']['end_sites'];
}

export function makeRig(m: Manifest): Rig {
  const sk = m.skeleton;
  const J = sk.names.length, E = sk.end_sites.length;
  const rest: number[][] = [];
  for (let j = 0; j < J; j++) {
    const p = sk.parents[j], o = sk.offsets[j];
    rest.push(p < 0 ? [...o] : [rest[p][0] + o[0], rest[p][1] + o[1], rest[p][2] + o[2]]);
  }
  const segments: [number, number][] = [];
  for (let j = 1; j < J; j++) segments.push([sk.parents[j], j]);
  sk.end_sites.forEach((e, k) => {
    const q = rest[e.parent];
    rest.push([q[0] + e.offset[0], q[1] + e.offset[1], q[2] + e.offset[2]]);
    segments.push([e.parent, J + k]);
  });
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (const p of rest) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
  const size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  return {
    parents: [...sk.parents], joints: J, points: J + E, segments,
    size: size > 1e-9 ? size : 1,
    upAxis: m.features.up_axis, groundHeight: m.features.ground_height, frameTime: m.frame_time,
    endSites: sk.end_sites,
  };
}

/** FK of every frame of `pose`: (F, J + E, 3) positions, joints then End Sites, file units. */
export function rigPositions(rig: Rig, pose: LocalPose): Float64Array {
  const F = pose.frames, J = rig.joints, P = rig.points, E = P - J;
  const { pos, glob } = fk(rig.parents, pose);
  const ends = endSitePositions(rig.endSites, pos, glob, F, J);
  const out = new Float64Array(F * P * 3);
  for (let f = 0; f < F; f++) {
    out.set(pos.subarray(f * J * 3, (f + 1) * J * 3), f * P * 3);
    out.set(ends.subarray(f * E * 3, (f + 1) * E * 3), (f * P + J) * 3);
  }
  return out;
}

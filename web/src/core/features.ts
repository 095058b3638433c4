/**
 * Decoding model features back into local joint transforms, a port of trainer/motion/features.py decode.
 * The layout comes from manifest.features.slices (see shared/FEATURES.md); nothing here knows
 * channel indices. Slice kinds: root_height (1), root_velocity (2: side, forward per frame),
 * yaw_rate (1, "heading" only, radians per frame), root_rotation (R), rotation (R per joint),
 * position (3 per joint), contact (1, ignored on decode); R = 6 ("6d"), 4 ("quaternion",
 * w x y z) or 3 ("euler", radians in the joint's channel order).
 *
 * Heading: forward0 is +Z for a Y-up skeleton and +Y for a Z-up one, side = up x forward0, and
 * R_up(theta) turns forward0 toward side.
 */
import type { Features, FeatureSlice, Manifest, Skeleton } from './manifest';
import { axis_angle_matrix, euler_to_matrix, matmul3, quat_to_matrix, sixd_to_matrix } from './rotations';

/** Local transforms of one motion. */
export interface LocalPose {
  frames: number;
  joints: number;
  /** (F, J, 3) local translations, file units. */
  trans: Float64Array;
  /** (F, J, 3, 3) local rotations, row-major. */
  rots: Float64Array;
}

/** forward0 and side (= up x forward0) of an up axis. */
export function groundAxes(up: 1 | 2): { forward: [number, number, number]; side: [number, number, number] } {
  return up === 1 ? { forward: [0, 0, 1], side: [1, 0, 0] } : { forward: [0, 1, 0], side: [-1, 0, 0] };
}

/** The joint's Euler order from its rotation channels, e.g. "ZXY"; "" when it has none. */
export function rotationOrder(skel: Skeleton, j: number): string {
  return skel.channels[j].filter((c) => c.endsWith('rotation')).map((c) => c[0]).join('');
}

/** (L, R) rows of one rotation representation -> (L, 3, 3). */
function decodeRot(rows: Float64Array, representation: Features['representation'], order: string, out: Float64Array): void {
  if (representation === '6d') sixd_to_matrix(rows, out);
  else if (representation === 'quaternion') quat_to_matrix(rows, out);
  else {
    for (let i = 0; i < rows.length; i++) rows[i] *= 180.0 / Math.PI;
    euler_to_matrix(rows, order || 'ZXY', out);
  }
}

/** Channels [s.offset, s.offset + s.size) of x (C, L), transposed to (L, size). */
function gather(x: ArrayLike<number>, s: FeatureSlice, L: number, out: Float64Array): Float64Array {
  for (let k = 0; k < s.size; k++) {
    const row = (s.offset + k) * L;
    for (let i = 0; i < L; i++) out[i * s.size + k] = x[row + i];
  }
  return out;
}

function sliceOf(ft: Features, kind: FeatureSlice['kind']): FeatureSlice {
  const s = ft.slices.find((q) => q.kind === kind);
  if (!s) throw new Error(`features/slices: has no ${kind} slice`);
  return s;
}

/**
 * Features (C, L) of one sample, denormalized, C-order -> local translations and rotations.
 *
 * start: position and yaw (radians) of frame 0; default: origin, yaw 0. Only the planar part of
 * start.position is used; the height comes from the features.
 */
export function decode(m: Pick<Manifest, 'features' | 'skeleton'>, x: ArrayLike<number>, L: number, start?: { position: number[]; yaw: number }): LocalPose {
  const ft = m.features, skel = m.skeleton;
  const C = ft.num_channels, J = skel.names.length;
  if (x.length !== C * L) throw new Error(`features have ${x.length} values, the layout needs num_channels * frames = ${C} * ${L}`);
  const up = ft.up_axis;
  const { side, forward } = groundAxes(up);
  const st = start ?? { position: [0, 0, 0], yaw: 0 };
  const trans = new Float64Array(L * J * 3), rots = new Float64Array(L * J * 9);
  for (let f = 0; f < L; f++) {
    for (let j = 0; j < J; j++) {
      const o = (f * J + j) * 3, r = (f * J + j) * 9;
      trans[o] = skel.offsets[j][0]; trans[o + 1] = skel.offsets[j][1]; trans[o + 2] = skel.offsets[j][2];
      rots[r] = 1; rots[r + 4] = 1; rots[r + 8] = 1;
    }
  }
  for (const [j, a, v] of ft.static_positions) {
    for (let f = 0; f < L; f++) trans[(f * J + j) * 3 + a] = v;
  }
  const maxSize = Math.max(...ft.slices.map((s) => s.size));
  const rows = new Float64Array(L * maxSize), mats = new Float64Array(L * 9);

  // Root: rotation, heading, then position integrated from the per-frame planar velocity.
  const rootSlice = sliceOf(ft, 'root_rotation');
  decodeRot(gather(x, rootSlice, L, rows).subarray(0, L * rootSlice.size), ft.representation, rotationOrder(skel, 0), mats);
  const vel = sliceOf(ft, 'root_velocity'), hgt = sliceOf(ft, 'root_height');
  const heading = ft.root_encoding === 'heading';
  const yaw = heading ? sliceOf(ft, 'yaw_rate') : null;
  const planar = [st.position[0] ?? 0, st.position[1] ?? 0, st.position[2] ?? 0];
  planar[up] = 0;
  const Ryaw = new Float64Array(9), tmp = new Float64Array(9);
  let theta = st.yaw;
  const p = planar.slice();
  for (let f = 0; f < L; f++) {
    const r0 = f * J * 9, t0 = f * J * 3;
    if (heading) {
      axis_angle_matrix(up, theta, Ryaw, 0);
      matmul3(Ryaw, 0, mats, f * 9, tmp, 0);
      rots.set(tmp, r0);
    } else {
      rots.set(mats.subarray(f * 9, f * 9 + 9), r0);
    }
    trans[t0] = p[0]; trans[t0 + 1] = p[1]; trans[t0 + 2] = p[2];
    trans[t0 + up] = x[hgt.offset * L + f];
    if (f + 1 < L) {
      // Displacement f -> f+1 in the heading frame at f (or world axes), rotated into the world.
      const vs = x[vel.offset * L + f], vf = x[(vel.offset + 1) * L + f];
      const d0 = vs * side[0] + vf * forward[0], d1 = vs * side[1] + vf * forward[1], d2 = vs * side[2] + vf * forward[2];
      if (heading) {
        p[0] += Ryaw[0] * d0 + Ryaw[1] * d1 + Ryaw[2] * d2;
        p[1] += Ryaw[3] * d0 + Ryaw[4] * d1 + Ryaw[5] * d2;
        p[2] += Ryaw[6] * d0 + Ryaw[7] * d1 + Ryaw[8] * d2;
        theta += x[yaw!.offset * L + f];
      } else {
        p[0] += d0; p[1] += d1; p[2] += d2;
      }
    }
  }

  // Every other joint: its rotation or its changing position channels.
  for (const s of ft.slices) {
    if (s.kind !== 'rotation' && s.kind !== 'position') continue;
    const j = s.joint as number;
    gather(x, s, L, rows);
    if (s.kind === 'rotation') {
      decodeRot(rows.subarray(0, L * s.size), ft.representation, rotationOrder(skel, j), mats);
      for (let f = 0; f < L; f++) rots.set(mats.subarray(f * 9, f * 9 + 9), (f * J + j) * 9);
    } else {
      for (let f = 0; f < L; f++) trans.set(rows.subarray(f * 3, f * 3 + 3), (f * J + j) * 3);
    }
  }
  return { frames: L, joints: J, trans, rots };
}

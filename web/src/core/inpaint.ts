/**
 * Conditioning by inpainting (shared/DIFFUSION.md "Conditioning by inpainting"; the Python twin is
 * trainer/learn/inpaint.py, same names): every edit is known values `x_known` and a mask `mask`,
 * both (C, L) (or (B, C, L) for a batch) in normalized feature space, mask 0 (generate) or 1
 * (fixed). The sampler (sampler.ts) replaces the network's x0 on the mask after every call.
 *
 * Here: the rule itself (inpaint_x0), the masks of a request (keep_mask for kept pieces of a
 * source, joint_channels for body parts, combine_parts for the picked part of one motion with
 * the rest of another, path_root for a root path on the ground), and what happens after foot
 * locking (the fixed joints' rotations put back; after smoothing: joins.ts restore_and_blend).
 * Pure functions; every error names the bad value.
 */
import type { LocalPose } from './features';
import { groundAxes, rotationOrder } from './features';
import { matrix_to_6d, matrix_to_euler_continuous, matrix_to_quat, quat_continuous } from './rotations';
import { smoothTime } from './smoothing';
import type { FeatureSlice, Manifest } from './manifest';

/** Known values and mask, the same shape: (C, L) for one motion or (B, C, L) for a batch. x_guide
 *  and guide (optional, together, the same shape): the values an SDEdit start begins from where
 *  guide is 1 and the mask 0 (start_clean; context_guide, keep_guide). */
export interface Known {
  x_known: Float32Array;
  mask: Float32Array;
  x_guide?: Float32Array;
  guide?: Float32Array;
}

/** A kept piece, seconds: source time src_start to src_end (inclusive), written at output time out_start. */
export interface Piece {
  src_start: number;
  src_end: number;
  out_start: number;
}

const ROOT_KINDS: readonly FeatureSlice['kind'][] = ['root_height', 'root_velocity', 'yaw_rate', 'root_rotation'];
/** A joint's own pose channels (no path, no contact). */
const POSE_KINDS: readonly FeatureSlice['kind'][] = ['root_rotation', 'rotation', 'position'];

/** Frame of a time in seconds: round(seconds / ft), halves up (computed as seconds / ft, not seconds * fps). */
export function frame_of(seconds: number, frameTime: number): number {
  return Math.floor(seconds / frameTime + 0.5);
}

/** x0 = mask * x_known + (1 - mask) * x0, in place (or into out); arrays of equal length. A
 *  selection (mask > 0.5), not arithmetic, so the fixed values come back bit for bit. */
export function inpaint_x0(x0: Float32Array, known: Known, out: Float32Array = x0): Float32Array {
  const { x_known, mask } = known, n = x0.length;
  if (x_known.length !== n || mask.length !== n || out.length !== n) {
    throw new Error(`inpaint_x0: x0 has ${n} values, x_known ${x_known.length}, mask ${mask.length}; expected the same (B, C, L)`);
  }
  for (let i = 0; i < n; i++) out[i] = mask[i] > 0.5 ? x_known[i] : x0[i];
  return out;
}

/**
 * The clean motion of an SDEdit start (shared/DIFFUSION.md "Start"), into a new array: x_known on
 * the mask, else x_guide where the request's guide is 1, else the clip windows x_clip; all (B, C, L).
 */
export function start_clean(x_clip: Float32Array, known: Known): Float32Array {
  const { x_known, mask, x_guide, guide } = known, n = x_clip.length;
  if (x_known.length !== n || mask.length !== n) throw new Error(`start_clean: the clip windows have ${n} values, the request ${mask.length}; expected the same (B, C, L)`);
  if (!x_guide !== !guide) throw new Error('start_clean: x_guide and guide come together');
  if (guide && (guide.length !== n || x_guide!.length !== n)) throw new Error(`start_clean: the guide has ${guide.length} values, expected ${n}`);
  const out = new Float32Array(n);
  for (let i = 0; i < n; i++) out[i] = mask[i] > 0.5 ? x_known[i] : guide && guide[i] > 0.5 ? x_guide![i] : x_clip[i];
  return out;
}

/** (B, C, L): what an SDEdit start holds to (x_known or x_guide) and blends the clip window
 *  against (blend_joins): the mask, and the guide where the request has one (inpaint.py start_mask). */
export function start_mask(known: Known): Float32Array {
  const { mask, guide } = known;
  if (!guide) return mask;
  const out = new Float32Array(mask.length);
  for (let i = 0; i < out.length; i++) out[i] = Math.max(mask[i], guide[i]);
  return out;
}

/** Two requests of one shape as one; where both fix a value, the second's wins (and so does its guide). */
export function merge(first: Known, second: Known): Known {
  const n = first.mask.length;
  if (second.mask.length !== n) throw new Error(`merge: requests of ${n} and ${second.mask.length} values, expected one shape`);
  const x_known = new Float32Array(n), mask = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const two = second.mask[i] > 0.5;
    x_known[i] = two ? second.x_known[i] : first.x_known[i];
    mask[i] = Math.max(first.mask[i], second.mask[i]);
  }
  if (!first.guide && !second.guide) return { x_known, mask };
  const x_guide = new Float32Array(n), guide = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const two = !!second.guide && second.guide[i] > 0.5, one = !!first.guide && first.guide[i] > 0.5;
    x_guide[i] = two ? second.x_guide![i] : one ? first.x_guide![i] : 0;
    guide[i] = two || one ? 1 : 0;
  }
  return { x_known, mask, x_guide, guide };
}

/** A (C, L) request repeated for B motions: (B, C, L). */
export function tile_known(known: Known, B: number): Known {
  if (!(Number.isInteger(B) && B >= 1)) throw new Error(`tile_known: batch is ${B}, expected a whole number >= 1`);
  const n = known.mask.length;
  const tile = (a: Float32Array) => {
    const out = new Float32Array(B * n);
    for (let b = 0; b < B; b++) out.set(a, b * n);
    return out;
  };
  const out: Known = { x_known: tile(known.x_known), mask: tile(known.mask) };
  if (known.guide) Object.assign(out, { x_guide: tile(known.x_guide!), guide: tile(known.guide) });
  return out;
}

/** Joint index of each name, or an error naming the unknown one and a few known ones. */
function jointIndices(m: Pick<Manifest, 'skeleton'>, names: string[]): number[] {
  const all = m.skeleton.names;
  return names.map((name) => {
    const j = all.indexOf(name);
    if (j < 0) throw new Error(`joint ${JSON.stringify(name)} is not in the skeleton (its joints: ${all.slice(0, 6).join(', ')}${all.length > 6 ? ', …' : ''})`);
    return j;
  });
}

/** Per joint, whether it is in the union of the subtrees of `roots` (joint indices). */
export function subtree(parents: ArrayLike<number>, roots: number[]): boolean[] {
  const inside = Array.from({ length: parents.length }, () => false);
  for (const r of roots) inside[r] = true;
  for (let j = 0; j < parents.length; j++) if (parents[j] >= 0 && inside[parents[j]]) inside[j] = true; // parents come first
  return inside;
}

/** Channels (C) of the slices of the given joints: root slices when the joint is the root, else the joint's own slices. */
function channelsOfJoints(m: Pick<Manifest, 'features'>, joints: (j: number) => boolean): Uint8Array {
  const ch = new Uint8Array(m.features.num_channels);
  for (const s of m.features.slices) {
    if (joints(ROOT_KINDS.includes(s.kind) ? 0 : (s.joint ?? 0))) ch.fill(1, s.offset, s.offset + s.size);
  }
  return ch;
}

/**
 * The channels (C, 1 = fixed) a body-part piece fixes: the slices whose joint is in the union of
 * the named joints' subtrees; the root's slices only when the root itself is named.
 */
export function joint_channels(m: Pick<Manifest, 'skeleton' | 'features'>, names: string[]): Uint8Array {
  if (!names.length) throw new Error('joint_channels: no joints named');
  const inside = subtree(m.skeleton.parents, jointIndices(m, names));
  return channelsOfJoints(m, (j) => inside[j]);
}

/**
 * The pieces as frames [a, b, o] (source frames a..b to output frames o..o + b - a), in the given
 * order, or an Error naming the piece when one lies outside the source (S frames), does not fit the
 * output's L frames, or overlaps another in the output (inpaint.py check_pieces).
 */
export function check_pieces(ft: number, S: number, pieces: Piece[], L: number): [number, number, number][] {
  if (!pieces.length) throw new Error('no piece to keep');
  const out: [number, number, number][] = [];
  const sec = (t: number) => `${Number(t.toFixed(3))} s`;
  pieces.forEach((p, k) => {
    const name = `piece ${k + 1} (${sec(p.src_start)} to ${sec(p.src_end)} at ${sec(p.out_start)})`;
    if (![p.src_start, p.src_end, p.out_start].every(Number.isFinite)) throw new Error(`${name}: its times must be numbers`);
    const a = frame_of(p.src_start, ft), b = frame_of(p.src_end, ft), o = frame_of(p.out_start, ft);
    if (a < 0 || b < a || b >= S) {
      throw new Error(`${name}: source frames ${a} to ${b}, the source has frames 0 to ${S - 1} (${sec((S - 1) * ft)}) and a piece must not end before it starts`);
    }
    if (o < 0 || o + b - a >= L) {
      throw new Error(`${name}: output frames ${o} to ${o + b - a}, the output has frames 0 to ${L - 1} (${sec((L - 1) * ft)}): too short for the piece`);
    }
    out.forEach(([a2, b2, o2], q) => {
      const hi = o2 + b2 - a2;
      if (o <= hi && o + b - a >= o2) throw new Error(`${name} overlaps piece ${q + 1} in the output (frames ${Math.max(o, o2)} to ${Math.min(o + b - a, hi)})`);
    });
    out.push([a, b, o]);
  });
  return out;
}

/** The source's frame count S of normalized features (C, S), checked to be a whole number of frames. */
function sourceFrames(C: number, source: Float32Array): number {
  if (source.length % C !== 0 || source.length === 0) throw new Error(`the source has ${source.length} values, not a whole number of frames of ${C} channels`);
  return source.length / C;
}

/** The output length L, checked to be a whole number of frames. */
function outputFrames(L: number): number {
  if (!(Number.isInteger(L) && L >= 1)) throw new Error(`the output length is ${L} frames, expected a whole number >= 1`);
  return L;
}

/**
 * The request of kept pieces of a source (normalized features (C, S) on the model's layout): each
 * piece copies source frames a = round(src_start / ft) .. b = round(src_end / ft) to output frames
 * o = round(out_start / ft) .. o + b - a of an output of L frames. `channels` (C, 1 = fixed, from
 * joint_channels): the channels a piece fixes (default: all).
 */
export function keep_mask(m: Pick<Manifest, 'features' | 'frame_time'>, source: Float32Array, pieces: Piece[], frames: number,
  channels: Uint8Array | null = null): Known {
  const C = m.features.num_channels, L = outputFrames(frames), S = sourceFrames(C, source);
  if (channels && channels.length !== C) throw new Error(`the joint channels have ${channels.length} entries, the model has ${C} channels`);
  const x_known = new Float32Array(C * L), mask = new Float32Array(C * L);
  for (const [a, b, o] of check_pieces(m.frame_time, S, pieces, L)) {
    for (let c = 0; c < C; c++) {
      if (channels && !channels[c]) continue;
      for (let i = a; i <= b; i++) {
        x_known[c * L + o + i - a] = source[c * S + i];
        mask[c * L + o + i - a] = 1;
      }
    }
  }
  return { x_known, mask };
}

/**
 * x_guide and guide (C, L = frames) of kept pieces: the source's whole pose, every channel, on every
 * output frame a piece maps (also the channels the piece does not fix), so that an SDEdit start
 * begins the generated rest at the same moment of the source as the part kept beside it. Pieces
 * as keep_mask (and refused as it refuses them).
 */
export function keep_guide(m: Pick<Manifest, 'features' | 'frame_time'>, source: Float32Array, pieces: Piece[], frames: number): { x_guide: Float32Array; guide: Float32Array } {
  const all = keep_mask(m, source, pieces, frames);
  return { x_guide: all.x_known, guide: all.mask };
}

/**
 * x_guide and guide (C, L = frames) around kept pieces (inpaint.py context_guide): each output frame
 * that no piece maps (and that lies within `width` frames of a piece, when a width is given) takes the
 * source frame the nearest piece's own timing puts there (before a piece of source frames a..b at
 * output o: a - d with d = o - f; after it: b + d with d = f - (o + b - a)), on every channel, where
 * the source has that frame; the earlier piece wins a tie. An SDEdit start then continues each piece
 * as its source did, and between two pieces goes from one's continuation to the other's halfway.
 * width: frames, Infinity (what a request uses) for no bound. Pieces as keep_mask (and refused as it
 * refuses them).
 */
export function context_guide(m: Pick<Manifest, 'features' | 'frame_time'>, source: Float32Array, pieces: Piece[], frames: number,
  width = Infinity): { x_guide: Float32Array; guide: Float32Array } {
  const C = m.features.num_channels, L = outputFrames(frames), S = sourceFrames(C, source);
  const runs = check_pieces(m.frame_time, S, pieces, L).map(([a, b, o]) => ({ a, b, o })).sort((x, y) => x.o - y.o);
  const x_guide = new Float32Array(C * L), guide = new Float32Array(C * L);
  for (let f = 0; f < L; f++) {
    if (runs.some(({ a, b, o }) => f >= o && f <= o + b - a)) continue;
    let best = -1, bestD = Infinity;
    for (const { a, b, o } of runs) {
      const e = o + b - a, d = f < o ? o - f : f - e, s = f < o ? a - d : b + d;
      if (d <= width && s >= 0 && s < S && d < bestD) { bestD = d; best = s; }
    }
    if (best < 0) continue;
    for (let c = 0; c < C; c++) {
      x_guide[c * L + f] = source[c * S + best];
      guide[c * L + f] = 1;
    }
  }
  return { x_guide, guide };
}

/** The request with a guide on every generated value, from its own x_known there (combine_parts
 *  holds the meeting joints' values of A and B off the mask). */
export function own_guide(known: Known): Known {
  const guide = new Float32Array(known.mask.length);
  for (let i = 0; i < guide.length; i++) guide[i] = known.mask[i] > 0.5 ? 0 : 1;
  return { x_known: known.x_known, mask: known.mask, x_guide: known.x_known.slice(), guide };
}

/** Where a picked part meets the rest: the picked subtrees' top joints (named joints not inside
 *  another named joint's subtree) and their parents, sorted. */
export function meeting_joints(m: Pick<Manifest, 'skeleton'>, names: string[]): number[] {
  const joints = jointIndices(m, names), parents = m.skeleton.parents;
  const tops = joints.filter((j) => !joints.some((k) => k !== j && subtree(parents, [k])[j]));
  return [...new Set([...tops, ...tops.filter((j) => parents[j] >= 0).map((j) => parents[j])])].sort((a, b) => a - b);
}

/**
 * The picked part of motion A with the rest of motion B, both normalized (C, L): A's values on
 * the picked joints' channels (joint_channels), B's on the others, every frame fixed except the
 * pose channels (rotation, position; root_rotation for the root, never the root's path) of the
 * meeting joints, which the network generates to harmonize the join.
 */
export function combine_parts(m: Pick<Manifest, 'skeleton' | 'features'>, a: Float32Array, b: Float32Array, names: string[]): Known {
  const C = m.features.num_channels;
  if (a.length !== b.length || a.length % C !== 0 || !a.length) {
    throw new Error(`combining parts needs two motions of one length: they have ${a.length / C} and ${b.length / C} frames of ${C} channels`);
  }
  const L = a.length / C;
  const picked = joint_channels(m, names), meet = new Set(meeting_joints(m, names));
  const free = new Uint8Array(C);
  for (const s of m.features.slices) {
    if (POSE_KINDS.includes(s.kind) && meet.has(s.joint ?? 0)) free.fill(1, s.offset, s.offset + s.size);
  }
  const x_known = new Float32Array(C * L), mask = new Float32Array(C * L);
  for (let c = 0; c < C; c++) {
    x_known.set((picked[c] ? a : b).subarray(c * L, (c + 1) * L), c * L);
    if (!free[c]) mask.fill(1, c * L, (c + 1) * L);
  }
  return { x_known, mask };
}


/**
 * After foot locking, fixed values win again: on every frame, the local rotations of the joints
 * whose rotation channels are all fixed there (mask (C, L) of this motion) are restored from `raw`
 * (the motion before locking, decoded from the fixed values). Returns a new pose.
 */
export function restore_fixed_rotations(m: Pick<Manifest, 'features'>, raw: LocalPose, locked: LocalPose, mask: Float32Array): LocalPose {
  const L = raw.frames, J = raw.joints, C = m.features.num_channels;
  if (mask.length !== C * L || locked.frames !== L || locked.joints !== J) {
    throw new Error(`restore_fixed_rotations: mask of ${mask.length} values for ${L} frames of ${C} channels, poses of ${raw.frames} and ${locked.frames} frames`);
  }
  const rots = locked.rots.slice();
  for (const s of m.features.slices) {
    if (s.kind !== 'rotation' && s.kind !== 'root_rotation') continue;
    const j = s.kind === 'root_rotation' ? 0 : (s.joint as number);
    for (let f = 0; f < L; f++) {
      let all = true;
      for (let k = 0; k < s.size; k++) all &&= mask[(s.offset + k) * L + f] > 0.5;
      if (!all) continue;
      const r = (f * J + j) * 9;
      rots.set(raw.rots.subarray(r, r + 9), r);
    }
  }
  return { frames: L, joints: J, trans: locked.trans, rots };
}

/**
 * A motion as a source: its normalized features z (C, L) with the local rotations of `pose`
 * written into the rotation slices of the joints whose rotations `pose` changed against `raw` (the
 * motion z decodes to), e.g. the legs foot locking bent; every other channel stays as it is. So a
 * later edit keeps the motion as shown and downloaded.
 */
export function features_with_rotations(m: Pick<Manifest, 'features' | 'normalization' | 'skeleton'>, z: Float32Array, raw: LocalPose, pose: LocalPose): Float32Array {
  const L = pose.frames, J = pose.joints, C = m.features.num_channels, rep = m.features.representation;
  if (z.length !== C * L || raw.frames !== L || raw.joints !== J) throw new Error(`features_with_rotations: ${z.length} values for ${L} frames of ${C} channels, poses of ${raw.frames} and ${L} frames`);
  if (pose.rots === raw.rots) return z;
  const out = z.slice(), mats = new Float64Array(L * 9), { mean, std } = m.normalization;
  for (const s of m.features.slices) {
    if (s.kind !== 'rotation') continue;
    const j = s.joint as number;
    let changed = false;
    for (let f = 0; f < L && !changed; f++) for (let k = 0; k < 9; k++) if (pose.rots[(f * J + j) * 9 + k] !== raw.rots[(f * J + j) * 9 + k]) { changed = true; break; }
    if (!changed) continue;
    for (let f = 0; f < L; f++) mats.set(pose.rots.subarray((f * J + j) * 9, (f * J + j) * 9 + 9), f * 9);
    let rows: Float64Array;
    if (rep === '6d') rows = matrix_to_6d(mats);
    else if (rep === 'quaternion') rows = quat_continuous(matrix_to_quat(mats));
    else rows = matrix_to_euler_continuous(mats, rotationOrder(m.skeleton, j)).map((deg) => (deg * Math.PI) / 180);
    for (let k = 0; k < s.size; k++) {
      const c = s.offset + k;
      for (let f = 0; f < L; f++) out[c * L + f] = (rows[f * s.size + k] - mean[c]) / std[c];
    }
  }
  return out;
}

// ---- path --------------------------------------------------------------------------------------

/** A circle is this many equal chords, closed. */
export const CIRCLE_SEGMENTS = 128;
/** A clip whose net travel is under this x its mean ground speed does not travel: phi = 0. */
export const STILL = 0.1;
/** A clip whose walk_share is below this does not walk: a path request says so. */
export const WALKS = 0.5;
/** The heading is the path's direction smoothed over this Gaussian sigma (seconds): a polyline
 *  turns at its corners only, and a body whose heading jumps there jerks. */
export const TURN_SECONDS = 0.15;

/** The means over frames 0..F-2 of a clip's denormalized root_velocity (C, F normalized features):
 *  its length `speed` and its components `side`, `forward` (file units per frame). */
function rootVelocityMeans(m: Pick<Manifest, 'features' | 'normalization'>, clip: Float32Array): { speed: number; side: number; forward: number } {
  const C = m.features.num_channels, F = clip.length / C;
  if (!Number.isInteger(F) || F < 1) throw new Error(`the clip has ${clip.length} values, not a whole number of frames of ${C} channels`);
  const vel = m.features.slices.find((s) => s.kind === 'root_velocity');
  if (!vel) throw new Error('features/slices: has no root_velocity slice');
  if (F < 2) return { speed: 0, side: 0, forward: 0 };
  const { mean, std } = m.normalization, c0 = vel.offset, c1 = vel.offset + 1, n = F - 1;
  let sum = 0, ms = 0, mf = 0;
  for (let i = 0; i < n; i++) {
    const vs = clip[c0 * F + i] * std[c0] + mean[c0], vf = clip[c1 * F + i] * std[c1] + mean[c1];
    sum += Math.hypot(vs, vf);
    ms += vs;
    mf += vf;
  }
  return { speed: sum / n, side: ms / n, forward: mf / n };
}

/**
 * The clip's own travel from its normalized features (C, F): `perFrame`, the mean over frames
 * 0..F-2 of |root_velocity| (file units per frame; divide by frame_time for the default speed),
 * and `phi`, its mean travel direction in the heading frame, atan2(mean side, mean forward), 0
 * when the mean velocity is under STILL x the mean speed (the clip does not travel).
 */
export function clip_travel(m: Pick<Manifest, 'features' | 'normalization'>, clip: Float32Array): { perFrame: number; phi: number } {
  const { speed, side, forward } = rootVelocityMeans(m, clip);
  return { perFrame: speed, phi: speed > 0 && Math.hypot(side, forward) >= STILL * speed ? Math.atan2(side, forward) : 0 };
}

/**
 * How much of its track a clip's root covers in one direction of the body's own frame
 * (inpaint_path.py walk_share): |mean root_velocity| over the mean |root_velocity| (frames 0..F-2)
 * of its normalized features (C, F), root_velocity being in the heading frame (the world's under
 * root_encoding "world"). 1 for a walk, also one that turns; near 0 for a clip that sways or steps
 * about in place; 0 when the root does not move.
 */
export function walk_share(m: Pick<Manifest, 'features' | 'normalization'>, clip: Float32Array): number {
  const { speed, side, forward } = rootVelocityMeans(m, clip);
  return speed > 0 ? Math.hypot(side, forward) / speed : 0;
}

/** What a path request adds to its summary when the clip's root does not walk (walk_share below
 *  WALKS): its body is carried along the path and its feet slide (inpaint_path.py path_note). '' otherwise. */
export function path_note(share: number): string {
  if (share >= WALKS) return '';
  return `; the clip's root does not walk (its steps lead one way on ${(100 * share).toFixed(0)}% of its track), so on ` +
    'a path its body is carried along and its feet slide';
}

/** A straight path ahead: (0, 0) to (0, length). */
export function line_points(length: number): number[][] {
  if (!(length > 0 && Number.isFinite(length))) throw new Error(`the line's length is ${length}, expected a number > 0`);
  return [[0, 0], [0, length]];
}

/** A closed circle of `radius` through the origin, starting along forward0 and turning toward
 *  side: p_k = (R (1 - cos(2 pi k / N)), R sin(2 pi k / N)), k = 0..N (p_N = p_0). */
export function circle_points(radius: number, segments = CIRCLE_SEGMENTS): number[][] {
  if (!(radius > 0 && Number.isFinite(radius))) throw new Error(`the circle's radius is ${radius}, expected a number > 0`);
  const pts: number[][] = [];
  for (let k = 0; k < segments; k++) {
    const a = (2 * Math.PI * k) / segments;
    pts.push([radius * (1 - Math.cos(a)), radius * Math.sin(a)]);
  }
  pts.push([...pts[0]]);
  return pts;
}

/** The points with repeated consecutive ones dropped; an error when fewer than two distinct remain or a value is not a number. */
export function clean_points(points: number[][]): number[][] {
  points.forEach((p, k) => {
    if (p.length !== 2 || !p.every(Number.isFinite)) throw new Error(`path point ${k + 1} is ${JSON.stringify(p)}, expected two numbers (a, b)`);
  });
  const out = points.filter((p, k) => k === 0 || p[0] !== points[k - 1][0] || p[1] !== points[k - 1][1]);
  if (out.length < 2) throw new Error(`a path needs at least two distinct points, it has ${out.length}`);
  return out;
}

/** Total length of a polyline of (a, b) points. */
export function path_length(points: number[][]): number {
  let s = 0;
  for (let k = 1; k < points.length; k++) s += Math.hypot(points[k][0] - points[k - 1][0], points[k][1] - points[k - 1][1]);
  return s;
}

/** The ground point at arc length s along the polyline (closed: s wraps around its length; open: clamped to it). */
export function point_at(points: number[][], cum: number[], s: number, closed: boolean): [number, number] {
  const total = cum[cum.length - 1];
  s = closed ? s - total * Math.floor(s / total) : Math.min(Math.max(s, 0), total);
  let k = 0; // the segment k..k+1 with cum[k] <= s < cum[k + 1] (numpy searchsorted, side right)
  while (k < points.length - 2 && cum[k + 1] <= s) k++;
  const u = (s - cum[k]) / (cum[k + 1] - cum[k]);
  return [points[k][0] + u * (points[k + 1][0] - points[k][0]), points[k][1] + u * (points[k + 1][1] - points[k][1])];
}

const wrapAngle = (x: number) => Math.atan2(Math.sin(x), Math.cos(x));

/**
 * The root of an L-frame motion walking a ground path (points (a, b) along side and forward0, file
 * units; at least 2 distinct) at `speed` file units per second: frame i at arc length
 * s_i = speed * ft * i (a `closed` path wraps; an open one must be long enough), facing the path's
 * direction unwrapped and smoothed over TURN_SECONDS (smoothTime, ends clamped). phi: the clip's
 * mean travel direction in its heading frame (clip_travel). Returns the request (root_velocity and
 * yaw_rate fixed on every frame, nothing else) and the start state {position: p_0, yaw: theta_0}.
 */
export function path_root(m: Pick<Manifest, 'features' | 'normalization' | 'frame_time'>, points: number[][], frames: number,
  speed: number, phi = 0, closed = false): Known & { start: { position: number[]; yaw: number } } {
  const ft = m.frame_time, L = frames, C = m.features.num_channels, heading = m.features.root_encoding === 'heading';
  const p = clean_points(points);
  if (!(speed > 0 && Number.isFinite(speed))) throw new Error(`the speed is ${speed}, expected a number above 0 (file units per second)`);
  if (!(Number.isInteger(L) && L >= 2)) throw new Error(`a path needs at least 2 frames, the motion has ${L}`);
  const step = speed * ft, need = step * (L - 1), have = path_length(p);
  if (!closed && need > have * (1 + 1e-9)) {
    throw new Error(`${L} frames at speed ${Number(speed.toPrecision(4))} per second cover ${Number(need.toPrecision(4))} units, ` +
      `the path is only ${Number(have.toPrecision(4))} long: lower the speed, shorten the motion or draw a longer path`);
  }
  const cum = [0];
  for (let k = 1; k < p.length; k++) cum.push(cum[k - 1] + Math.hypot(p[k][0] - p[k - 1][0], p[k][1] - p[k - 1][1]));
  const pts = Array.from({ length: L }, (_, i) => point_at(p, cum, step * i, closed));
  // d_i = p_{i+1} - p_i and theta_i = psi_i - phi for i < L - 1; frame L - 1 repeats L - 2's.
  const d = Array.from({ length: L - 1 }, (_, i) => [pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]]);
  // psi_i unwrapped (each step wrapped and added to the last), smoothed over TURN_SECONDS.
  const raw = d.map(([da, db]) => Math.atan2(da, db));
  const psi = new Float64Array(L);
  psi[0] = raw[0];
  for (let i = 1; i < L - 1; i++) psi[i] = psi[i - 1] + wrapAngle(raw[i] - raw[i - 1]);
  psi[L - 1] = psi[L - 2];
  const theta = Array.from(smoothTime(psi, L, TURN_SECONDS / ft), (v) => v - phi);
  const { mean, std } = m.normalization;
  const x_known = new Float32Array(C * L), mask = new Float32Array(C * L);
  const put = (c: number, i: number, v: number) => {
    x_known[c * L + i] = (v - mean[c]) / std[c];
    mask[c * L + i] = 1;
  };
  for (const sl of m.features.slices) {
    for (let i = 0; i < L; i++) {
      const q = Math.min(i, L - 2);
      if (sl.kind === 'root_velocity') {
        const [da, db] = d[q], c = Math.cos(theta[q]), s = Math.sin(theta[q]);
        put(sl.offset, i, heading ? c * da - s * db : da); // R_up(-theta) d, (side, forward)
        put(sl.offset + 1, i, heading ? s * da + c * db : db);
      } else if (sl.kind === 'yaw_rate') {
        put(sl.offset, i, wrapAngle(theta[q + 1] - theta[q]));
      }
    }
  }
  const { side, forward } = groundAxes(m.features.up_axis);
  const position = [0, 1, 2].map((k) => pts[0][0] * side[k] + pts[0][1] * forward[k]);
  return { x_known, mask, start: { position, yaw: heading ? theta[0] : 0 } };
}

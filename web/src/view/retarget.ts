/**
 * The user's character on the model's skeleton: bones matched to joints by name, and each frame
 * of a motion (a core LocalPose) set on the bones, with the character's bind pose taken into
 * account. Pure apart from writing the bones' local quaternions and positions.
 *
 * Names. A bone matches a joint when the names are equal, else when they are equal after
 * normalizeBoneName (lower case; everything up to the last ':' or '|' dropped, as in
 * "mixamorig:Hips" or "Armature|Hips"; '_', '.', '-' and spaces dropped; then a leading
 * "mixamorig", "mixamorig1" or "bip01" dropped, which covers the loaders' sanitized
 * "mixamorigHips" and 3ds Max's "Bip01 Spine"). Exact matches are taken first; each bone and each
 * joint matches at most once (the first in file order wins).
 *
 * Spaces. The skeleton's file space F (BVH axes and units, the space core's fk works in) and the
 * character's armature space S (the frame of the parent of its top bones). S is taken to be F
 * turned by C, scaled by s and moved by d: x_S = s C x_F + d, where
 *   - C is one of the 24 turns that map the axes onto the axes (the identity; +-90 degrees
 *     about X, a Z-up clip's character exported to Y-up glTF; 90, 180 or 270 about the up axis,
 *     a character modelled facing another way; and the rest), whichever puts the matched bones'
 *     bind positions closest to the joints' rest positions (ties: the earlier in that order);
 *   - s is the ratio of their spreads (root-mean-square distance of the matched bind bones from
 *     the first matched one, over the same for the rest joints); with fewer than two matched
 *     bones, the first matched bone's bind height over its joint's rest height along the up axis,
 *     or 1 when either is zero;
 *   - d puts the first matched joint's rest position on its bone's bind position.
 * fileFromRoot maps the character root's own coordinates to F, so a character root given that
 * local matrix under a group in file coordinates stands on the skeleton as drawn.
 *
 * Retargeting rule. A BVH rest pose has identity local rotations at the OFFSETs, so every joint's
 * rest world rotation is the identity and a joint's world rotation Wj(t) (core fk's global
 * rotation, row-major 3x3, v_world = R v_local) is its turn away from rest. For a bone b matched
 * to joint j, with bind world rotation Bb in S:
 *     world(b, t) = (C Wj(t) C^-1) Bb
 * and for a bone that matches no joint, world(b, t) = world(parent, t) L_b, its bind local
 * rotation L_b (so it keeps its bind pose relative to its parent). The local rotation written is
 * local(b, t) = world(parent, t)^-1 world(b, t), with world(armature) = identity. Positions: the
 * top matched bones (no matched bone above them, normally the hips matched to the root joint)
 * are put at their joint's FK position mapped to S, s C P_j(t) + d, written in their parent's
 * space, so the character travels as the motion does, scaled to its size; every other bone
 * keeps its bind local position (a joint's position channels other than at the top are not
 * carried). Local scales are never written and are taken to be uniform. The bind pose is the
 * bones' local transforms as the character is when bound (character.ts loadCharacter first puts
 * them in the pose the skin was bound in).
 *
 * When the character's bind pose has the skeleton's rest positions (up to C, s, d), each matched
 * bone lands on its joint's FK position at every frame; an A-pose character bound to a T-pose
 * skeleton keeps its A-pose offset (the rule carries rotations away from rest, not positions).
 */
import * as THREE from 'three';
import { fkFrame, matrix_to_quat } from '../core/index';
import type { LocalPose, Skeleton } from '../core/index';

/** A file that is not a usable character; `problems` say what was found, one line each. */
export class CharacterError extends Error {
  constructor(message: string, readonly problems: string[] = []) {
    super(message);
    this.name = 'CharacterError';
  }
}

/** The key two names are compared by when they are not equal; see the file comment. */
export function normalizeBoneName(name: string): string {
  let s = name.toLowerCase();
  const cut = Math.max(s.lastIndexOf(':'), s.lastIndexOf('|'));
  if (cut >= 0 && cut < s.length - 1) s = s.slice(cut + 1);
  s = s.replace(/[\s_.\-]+/g, '');
  const stripped = s.replace(/^(mixamorig\d*|bip0*1)/, '');
  return stripped || s;
}

/**
 * Which bone each joint gets: boneOfJoint[j] is an index into boneNames or -1; `missing` lists
 * the joints no bone matches, `extra` the bones that match no joint (both in their own order).
 */
export function matchBones(boneNames: string[], jointNames: string[]): { boneOfJoint: number[]; missing: string[]; extra: string[] } {
  const boneOfJoint = jointNames.map(() => -1), taken = new Set<number>();
  const pass = (key: (n: string) => string) => {
    const index = new Map<string, number>();
    boneNames.forEach((n, i) => { if (!taken.has(i) && !index.has(key(n))) index.set(key(n), i); });
    jointNames.forEach((n, j) => {
      const i = boneOfJoint[j] < 0 ? index.get(key(n)) : undefined;
      if (i !== undefined && !taken.has(i)) { boneOfJoint[j] = i; taken.add(i); }
    });
  };
  pass((n) => n);
  pass(normalizeBoneName);
  return {
    boneOfJoint,
    missing: jointNames.filter((_, j) => boneOfJoint[j] < 0),
    extra: boneNames.filter((_, i) => !taken.has(i)),
  };
}

/** A character bound to a skeleton (bindCharacter), ready for poseCharacter. */
export interface CharacterBinding {
  root: THREE.Object3D;
  /** Per joint, its bone, or null when the character has none. */
  bones: (THREE.Bone | null)[];
  /** Joints no bone matches, and bones that match no joint (these keep their bind pose). */
  missing: string[];
  extra: string[];
  /** Every posed bone, parents before children: the bone trees under the armature. */
  order: THREE.Bone[];
  /** Per posed bone: its parent's index in `order` (-1: the armature), its joint (-1: none), whether it takes its joint's position. */
  parentOf: Int32Array;
  jointOf: Int32Array;
  placed: Uint8Array;
  /** Per posed bone: bind local rotation, and bind world rotation in S. */
  bindLocal: THREE.Quaternion[];
  bindWorld: THREE.Quaternion[];
  /** Per placed bone: the inverse of its parent's world matrix in S (constant: every bone above a
   *  placed one matches no joint and keeps its bind pose), null for the others and under the armature. */
  parentInverse: (THREE.Matrix4 | null)[];
  /** x_S = scale * C x_F + offset (see the file comment); axes names C ("identity", "+90 about X", "180 about Y", "+120 about (1, 1, 1)"). */
  axes: string;
  turn: THREE.Quaternion;
  scale: number;
  offset: THREE.Vector3;
  /** Root-mean-square distance of the matched bind bones from the fitted rest joints, over their spread (0: the bind pose is the rest pose). */
  misfit: number;
  /** The character root's local matrix that stands it on the skeleton in file coordinates. */
  fileFromRoot: THREE.Matrix4;
  parents: number[];
  /** Scratch for poseCharacter, (J, 3), (J, 9) and (J, 4) twice over; allocated once. */
  scratch: Scratch;
}

interface Scratch {
  /** FK positions (J, 3), rotations (J, 9) and their quaternions (J, 4, w x y z) of the two frames blended. */
  pos: [Float64Array, Float64Array];
  rot: [Float64Array, Float64Array];
  quat: [Float64Array, Float64Array];
  /** Per posed bone, its world rotation in S at the frame posed. */
  world: THREE.Quaternion[];
}

function scratch(joints: number, bones: number): Scratch {
  const two = (n: number): [Float64Array, Float64Array] => [new Float64Array(joints * n), new Float64Array(joints * n)];
  return { pos: two(3), rot: two(9), quat: two(4), world: Array.from({ length: bones }, () => new THREE.Quaternion()) };
}

/** A turn's name: "identity", or its angle (degrees, + for counter-clockwise about a positive
 *  axis) about a coordinate axis ("-90 about X", "180 about Y") or a diagonal ("+120 about (1, -1, 1)"). */
export function turnName(q: THREE.Quaternion): string {
  const w = Math.max(-1, Math.min(1, q.w)), half = Math.acos(Math.abs(w)), deg = Math.round((2 * half * 180) / Math.PI);
  if (deg === 0) return 'identity';
  const sign = w < 0 ? -1 : 1, axis = [q.x, q.y, q.z].map((c) => (sign * c) / Math.sin(half));
  const big = axis.map((c) => Math.round(c / Math.max(...axis.map(Math.abs))));
  const single = big.filter((c) => c !== 0).length === 1;
  if (single) {
    const k = big.findIndex((c) => c !== 0), neg = big[k] < 0;
    return deg === 180 ? `180 about ${'XYZ'[k]}` : `${neg ? '-' : '+'}${deg} about ${'XYZ'[k]}`;
  }
  return `${deg === 180 ? '' : '+'}${deg} about (${big.join(', ')})`;
}

/** The 24 turns that map the coordinate axes onto themselves, in the order ties are broken: the
 *  identity, +-90 about X (Z-up rigs exported to Y-up), then turns about Y (a character modelled
 *  facing another way, Y-up) and about Z (the same, Z-up), then the rest. */
const CANDIDATES: { axes: string; q: THREE.Quaternion }[] = (() => {
  const about = (x: number, y: number, z: number, deg: number) =>
    new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(x, y, z).normalize(), (deg * Math.PI) / 180);
  const first = [about(1, 0, 0, 0), about(1, 0, 0, 90), about(1, 0, 0, -90), about(0, 1, 0, 90), about(0, 1, 0, 180),
    about(0, 1, 0, -90), about(0, 0, 1, 90), about(0, 0, 1, 180), about(0, 0, 1, -90), about(1, 0, 0, 180)];
  const all: THREE.Quaternion[] = [...first];
  const m = new THREE.Matrix4();
  // Every signed permutation matrix of determinant +1.
  for (const [a, b, c] of [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]]) {
    for (let signs = 0; signs < 8; signs++) {
      const e = new Array(16).fill(0);
      const sg = [signs & 1 ? -1 : 1, signs & 2 ? -1 : 1, signs & 4 ? -1 : 1];
      [a, b, c].forEach((col, row) => { e[row + 4 * col] = sg[row]; });
      e[15] = 1;
      m.fromArray(e);
      if (Math.abs(m.determinant() - 1) > 1e-9) continue;
      const q = new THREE.Quaternion().setFromRotationMatrix(m);
      if (!all.some((r) => Math.abs(Math.abs(r.dot(q)) - 1) < 1e-9)) all.push(q);
    }
  }
  return all.map((q) => ({ axes: turnName(q), q }));
})();

/** Up to n names, then "… (N in all)" (messages about bones and joints). */
export function someNames(names: string[], n = 8): string {
  return names.length <= n ? names.join(', ') : `${names.slice(0, n).join(', ')}, … (${names.length} in all)`;
}

/** Rest positions (J, 3) of the skeleton's joints in F: the OFFSETs chained, the root at its OFFSET. */
function restPositions(sk: Skeleton): THREE.Vector3[] {
  const out: THREE.Vector3[] = [];
  sk.names.forEach((_, j) => {
    const o = new THREE.Vector3().fromArray(sk.offsets[j]);
    out.push(sk.parents[j] < 0 ? o : o.add(out[sk.parents[j]]));
  });
  return out;
}

/** The bones of `root` in traversal order (parents first); throws CharacterError naming `source`
 *  when it has no skinned mesh or no bones. */
export function checkCharacter(root: THREE.Object3D, source: string): THREE.Bone[] {
  let skinned = 0;
  const all: THREE.Bone[] = [];
  root.traverse((o) => {
    if ((o as THREE.SkinnedMesh).isSkinnedMesh) skinned++;
    if ((o as THREE.Bone).isBone) all.push(o as THREE.Bone);
  });
  if (!skinned) throw new CharacterError(`${source} is not a character: it has no skinned mesh`, [
    `a character is a mesh skinned to bones (a glTF skin, an FBX deformer); ${source} has ${all.length ? `${all.length} bones but nothing skinned to them` : 'neither'}`]);
  if (!all.length) throw new CharacterError(`${source} is not a character: it has no bones`, [`its skinned mesh has no skeleton to move`]);
  return all;
}

/**
 * Bind `root` (a loaded character, in its bind pose) to the skeleton: match its bones to the
 * joints by name, record the bind pose in S and fit S to F (file comment). `upAxis`: the
 * skeleton's (1: Y, 2: Z), for the scale of a character with a single matched bone. `source`
 * names the character in errors. Throws CharacterError when root has no SkinnedMesh, no bones, or
 * no bone that matches a joint.
 */
export function bindCharacter(root: THREE.Object3D, sk: Skeleton, upAxis: 1 | 2, source = root.name || 'the character'): CharacterBinding {
  const all = checkCharacter(root, source);
  if ((root as THREE.Bone).isBone) throw new CharacterError(`${source}: its root is a bone`, ['bind the group that holds the bones and the mesh (a loaded scene)']);
  const J = sk.names.length;
  const m = matchBones(all.map((b) => b.name), sk.names);
  const first = m.boneOfJoint.findIndex((i) => i >= 0);
  if (first < 0) {
    throw new CharacterError(`none of the ${all.length} bones of ${source} matches a joint of the model's skeleton`, [
      `bones: ${someNames(all.map((b) => b.name))}`,
      `joints: ${someNames(sk.names)}`,
      'a bone matches a joint of the same name, also after dropping prefixes such as mixamorig:, Armature| or Bip01, case, and _ . - or spaces']);
  }
  // The armature: the parent of the top bone above the first matched one; posed: the bone trees under it.
  let top: THREE.Object3D = all[m.boneOfJoint[first]];
  while (top.parent && (top.parent as THREE.Bone).isBone) top = top.parent;
  const armature = top.parent!; // root is no bone, so the top bone has a parent
  const order: THREE.Bone[] = [];
  const walk = (b: THREE.Bone) => { order.push(b); for (const c of b.children) if ((c as THREE.Bone).isBone) walk(c as THREE.Bone); };
  for (const c of armature.children) if ((c as THREE.Bone).isBone) walk(c as THREE.Bone);
  const index = new Map(order.map((b, i) => [b, i]));
  const bones: (THREE.Bone | null)[] = sk.names.map((_, j) => {
    const b = m.boneOfJoint[j] >= 0 ? all[m.boneOfJoint[j]] : null;
    return b && index.has(b) ? b : null;
  });
  const jointOf = new Int32Array(order.length).fill(-1), parentOf = new Int32Array(order.length);
  bones.forEach((b, j) => { if (b) jointOf[index.get(b)!] = j; });
  order.forEach((b, i) => { parentOf[i] = (b.parent as THREE.Bone).isBone ? index.get(b.parent as THREE.Bone)! : -1; });

  // Bind pose in S: local rotations as they are now, world rotations and positions relative to the armature.
  root.updateMatrixWorld(true);
  const toS = armature.matrixWorld.clone().invert();
  const bindLocal = order.map((b) => b.quaternion.clone());
  const bindWorld: THREE.Quaternion[] = [], bindPosS: THREE.Vector3[] = [];
  const bindS = order.map((b) => new THREE.Matrix4().multiplyMatrices(toS, b.matrixWorld));
  order.forEach((_, i) => {
    const p = parentOf[i];
    bindWorld.push(p < 0 ? bindLocal[i].clone() : bindWorld[p].clone().multiply(bindLocal[i]));
    bindPosS.push(new THREE.Vector3().setFromMatrixPosition(bindS[i]));
  });
  const placed = new Uint8Array(order.length);
  const matchedAbove = (i: number): boolean => { for (let p = parentOf[i]; p >= 0; p = parentOf[p]) if (jointOf[p] >= 0) return true; return false; };
  order.forEach((_, i) => { placed[i] = jointOf[i] >= 0 && !matchedAbove(i) ? 1 : 0; });
  const parentInverse = order.map((_, i) => (placed[i] && parentOf[i] >= 0 ? bindS[parentOf[i]].clone().invert() : null));

  // Fit x_S = s C x_F + d on the matched bones.
  const rest = restPositions(sk);
  const pairs = bones.map((b, j) => (b ? [j, index.get(b)!] : null)).filter((x): x is number[] => x !== null);
  const [j0, i0] = pairs[0];
  const dF = pairs.map(([j]) => rest[j].clone().sub(rest[j0])), dS = pairs.map(([, i]) => bindPosS[i].clone().sub(bindPosS[i0]));
  const SF = dF.reduce((a, v) => a + v.lengthSq(), 0), SS = dS.reduce((a, v) => a + v.lengthSq(), 0);
  let s = 1;
  if (pairs.length >= 2 && SF > 1e-18 && SS > 1e-18) s = Math.sqrt(SS / SF);
  else {
    const hF = rest[j0].getComponent(upAxis), hS = bindPosS[i0].getComponent(upAxis);
    if (Math.abs(hF) > 1e-12 && Math.abs(hS) > 1e-12) s = Math.abs(hS / hF);
  }
  let best = CANDIDATES[0], bestErr = Infinity;
  const v = new THREE.Vector3();
  for (const c of CANDIDATES) {
    let err = 0;
    dF.forEach((f, k) => { err += v.copy(f).applyQuaternion(c.q).multiplyScalar(s).sub(dS[k]).lengthSq(); });
    if (err < bestErr - 1e-9 * Math.max(SS, 1e-30)) { best = c; bestErr = err; }
  }
  const turn = best.q.clone();
  const offset = bindPosS[i0].clone().sub(rest[j0].clone().applyQuaternion(turn).multiplyScalar(s));
  // fileFromRoot = Sim^-1 * (armature relative to the root)^-1, Sim = T(d) R(C) S(s).
  const sim = new THREE.Matrix4().compose(offset, turn, new THREE.Vector3(s, s, s));
  const armatureInRoot = root.matrixWorld.clone().invert().multiply(armature.matrixWorld);
  const fileFromRoot = sim.invert().multiply(armatureInRoot.invert());
  return {
    root, bones, missing: sk.names.filter((_, j) => !bones[j]),
    extra: order.filter((_, i) => jointOf[i] < 0).map((b) => b.name),
    order, parentOf, jointOf, placed, bindLocal, bindWorld, parentInverse,
    axes: best.axes, turn, scale: s, offset, misfit: SS > 0 ? Math.sqrt(bestErr / SS) : 0, fileFromRoot,
    parents: [...sk.parents], scratch: scratch(J, order.length),
  };
}

/**
 * The same binding for a copy of its character (SkeletonUtils.clone of the bound root, made
 * before any posing): the copy's bones are found at the same places in the hierarchy, the bind
 * data is shared. Throws when the copy's bone trees differ.
 */
export function bindClone(b: CharacterBinding, clone: THREE.Object3D): CharacterBinding {
  const src: THREE.Bone[] = [], dst: THREE.Bone[] = [];
  b.root.traverse((o) => { if ((o as THREE.Bone).isBone) src.push(o as THREE.Bone); });
  clone.traverse((o) => { if ((o as THREE.Bone).isBone) dst.push(o as THREE.Bone); });
  if (src.length !== dst.length || src.some((s, i) => s.name !== dst[i].name)) {
    throw new CharacterError(`${clone.name || 'the copy'} is not a copy of ${b.root.name || 'the bound character'}: its bones differ`);
  }
  const map = new Map(src.map((s, i) => [s, dst[i]]));
  return {
    ...b, root: clone,
    bones: b.bones.map((x) => (x ? map.get(x)! : null)),
    order: b.order.map((x) => map.get(x)!),
    scratch: scratch(b.parents.length, b.order.length),
  };
}

const tq = new THREE.Quaternion(), tq1 = new THREE.Quaternion(), tInv = new THREE.Quaternion(), tp = new THREE.Vector3(), tp1 = new THREE.Vector3();

/**
 * Set the bones of a bound character to frame `frame` of `pose` (the skeleton's (F, J) local
 * transforms, file units). A fractional frame blends the two frames around it: joint world
 * rotations slerped, FK positions blended linearly. Writes bone.quaternion of every posed bone
 * and bone.position of the placed ones (file comment); the caller updates matrices and renders.
 * Allocates nothing.
 */
export function poseCharacter(b: CharacterBinding, pose: LocalPose, frame: number): void {
  const J = b.parents.length;
  if (pose.joints !== J) throw new Error(`poseCharacter: the pose has ${pose.joints} joints, the binding's skeleton ${J}`);
  const F = pose.frames;
  const fc = Math.min(Math.max(frame, 0), F - 1), f0 = Math.floor(fc), f1 = Math.min(f0 + 1, F - 1), w = fc - f0;
  const { pos, rot, quat, world } = b.scratch;
  fkFrame(b.parents, pose, f0, pos[0], rot[0]);
  matrix_to_quat(rot[0], quat[0]);
  if (w > 0) {
    fkFrame(b.parents, pose, f1, pos[1], rot[1]);
    matrix_to_quat(rot[1], quat[1]);
  }
  tInv.copy(b.turn).invert();
  const { order, parentOf, jointOf, placed } = b;
  for (let i = 0; i < order.length; i++) {
    const bone = order[i], p = parentOf[i], j = jointOf[i], W = world[i];
    if (j >= 0) {
      const q0 = quat[0], o = j * 4;
      tq.set(q0[o + 1], q0[o + 2], q0[o + 3], q0[o]);
      if (w > 0) tq.slerp(tq1.set(quat[1][o + 1], quat[1][o + 2], quat[1][o + 3], quat[1][o]), w);
      W.copy(b.turn).multiply(tq).multiply(tInv).multiply(b.bindWorld[i]);
      if (p < 0) bone.quaternion.copy(W);
      else bone.quaternion.copy(tq.copy(world[p]).invert().multiply(W));
    } else {
      if (p < 0) W.copy(b.bindLocal[i]);
      else W.copy(world[p]).multiply(b.bindLocal[i]);
      bone.quaternion.copy(b.bindLocal[i]);
    }
    if (placed[i]) {
      const P0 = pos[0], P1 = pos[1], o = j * 3;
      tp.set(P0[o], P0[o + 1], P0[o + 2]);
      if (w > 0) tp.lerp(tp1.set(P1[o], P1[o + 1], P1[o + 2]), w);
      tp.applyQuaternion(b.turn).multiplyScalar(b.scale).add(b.offset);
      const inv = b.parentInverse[i];
      if (inv) tp.applyMatrix4(inv);
      bone.position.copy(tp);
    }
  }
}

/** Give the bound character's root the local transform that stands it on the skeleton: under a
 *  parent in file coordinates, its bones then sit on the joints (fileFromRoot). */
export function standOnSkeleton(b: CharacterBinding): void {
  b.fileFromRoot.decompose(b.root.position, b.root.quaternion, b.root.scale);
}

/**
 * Inverse kinematics of one joint chain, one frame at a time: a port of trainer/motion/ik.py
 * (FABRIK, the bend kept, the new local rotations). A chain is n >= 2 joint positions Q (n, 3)
 * from its top Q[0] (fixed) to its end Q[n - 1], with segment lengths L (n - 1), file units.
 * Matrices are 3x3 row-major; everything is in place on Float64Arrays. Foot locking calls these
 * once per leg and frame, so they allocate nothing: vectors (3) go through module scratch buffers
 * or an `out` the caller gives.
 */
import { matmul3 } from './rotations';

export const IK_ITERATIONS = 32;
export const IK_TOLERANCE = 1e-6;
const EPS = 1e-12;

/** |(x, y, z)| as sqrt(x^2 + y^2 + z^2): lengths in file units, far from overflow, so without
 *  Math.hypot's scaling (a call into V8's runtime, and the locking's most frequent call). */
export function norm3(x: number, y: number, z: number): number {
  return Math.sqrt(x * x + y * y + z * z);
}

function dist(a: ArrayLike<number>, i: number, b: ArrayLike<number>, j: number): number {
  const x = a[i] - b[j], y = a[i + 1] - b[j + 1], z = a[i + 2] - b[j + 2];
  return Math.sqrt(x * x + y * y + z * z);
}

/** FABRIK from the pose Q (n, 3) toward target (3), the top kept (ik.py fabrik). */
export function fabrik(Q: Float64Array, L: ArrayLike<number>, target: ArrayLike<number>): void {
  const n = Q.length / 3, e = (n - 1) * 3;
  let total = 0;
  for (let k = 0; k < n - 1; k++) total += L[k];
  const tol = IK_TOLERANCE * total, top0 = Q[0], top1 = Q[1], top2 = Q[2];
  const x = target[0] - top0, y = target[1] - top1, z = target[2] - top2, d = Math.sqrt(x * x + y * y + z * z);
  if (d >= total) {
    const s = 1 / Math.max(d, EPS);
    let reach = 0;
    for (let k = 1; k < n; k++) {
      reach += L[k - 1];
      Q[k * 3] = top0 + reach * ((target[0] - top0) * s);
      Q[k * 3 + 1] = top1 + reach * ((target[1] - top1) * s);
      Q[k * 3 + 2] = top2 + reach * ((target[2] - top2) * s);
    }
    return;
  }
  // each pass moves joint o to A + (Q[o] - A) L / |Q[o] - A|, at its segment's length from the joint
  // A just placed (the end on the target, then the top on its place), A kept in locals
  for (let it = 0; it < IK_ITERATIONS; it++) {
    if (!(dist(Q, e, target, 0) > tol)) break;
    let a0 = target[0], a1 = target[1], a2 = target[2];
    Q[e] = a0; Q[e + 1] = a1; Q[e + 2] = a2;
    for (let k = n - 2; k >= 0; k--) {
      const o = k * 3, x = Q[o] - a0, y = Q[o + 1] - a1, z = Q[o + 2] - a2;
      const s = L[k] / Math.max(Math.sqrt(x * x + y * y + z * z), EPS);
      a0 = a0 + x * s; a1 = a1 + y * s; a2 = a2 + z * s;
      Q[o] = a0; Q[o + 1] = a1; Q[o + 2] = a2;
    }
    a0 = top0; a1 = top1; a2 = top2;
    Q[0] = a0; Q[1] = a1; Q[2] = a2;
    for (let k = 0; k < n - 1; k++) {
      const o = (k + 1) * 3, x = Q[o] - a0, y = Q[o + 1] - a1, z = Q[o + 2] - a2;
      const s = L[k] / Math.max(Math.sqrt(x * x + y * y + z * z), EPS);
      a0 = a0 + x * s; a1 = a1 + y * s; a2 = a2 + z * s;
      Q[o] = a0; Q[o + 1] = a1; Q[o + 2] = a2;
    }
  }
}

/** out = a x b (3); out may not be a or b. */
function cross(a: ArrayLike<number>, b: ArrayLike<number>, out: Float64Array): Float64Array {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
  return out;
}

function dot(a: ArrayLike<number>, b: ArrayLike<number>): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/** The part of v across the unit direction u (3), into out (may be v; a new array without one). */
export function acrossUnit(v: ArrayLike<number>, u: ArrayLike<number>, out: Float64Array | number[] = [0, 0, 0]): Float64Array | number[] {
  const s = dot(v, u);
  const x = v[0] - s * u[0], y = v[1] - s * u[1], z = v[2] - s * u[2];
  out[0] = x; out[1] = y; out[2] = z;
  return out;
}

/** Unit direction (3, zero-safe) from Q's top to its end, into u; returns the distance (file units). */
export function chainAxis(Q: ArrayLike<number>, u: Float64Array): number {
  const e = Q.length - 3;
  const v0 = Q[e] - Q[0], v1 = Q[e + 1] - Q[1], v2 = Q[e + 2] - Q[2];
  const reach = norm3(v0, v1, v2), s = 1 / Math.max(reach, EPS);
  u[0] = v0 * s; u[1] = v1 * s; u[2] = v2 * s;
  return reach;
}

/** Sum (3) of the inner joints' offsets from the top of Q (n, 3), into out. */
export function innerSum(Q: ArrayLike<number>, out: Float64Array): Float64Array {
  const n = Q.length / 3;
  let b0 = 0, b1 = 0, b2 = 0;
  for (let k = 1; k < n - 1; k++) { b0 += Q[k * 3] - Q[0]; b1 += Q[k * 3 + 1] - Q[1]; b2 += Q[k * 3 + 2] - Q[2]; }
  out[0] = b0; out[1] = b1; out[2] = b2;
  return out;
}

const KU = new Float64Array(3), KB = new Float64Array(3), KR = new Float64Array(3), KX = new Float64Array(3);

/** The solved chain twisted about its top-to-end line so that its bend points the way of `bend` (ik.py keep_bend). */
export function keepBend(Q: Float64Array, bend: ArrayLike<number>): void {
  const n = Q.length / 3;
  if (n < 3) return;
  const u = KU, reach = chainAxis(Q, u);
  const b = acrossUnit(innerSum(Q, KB), u, KB), r = acrossUnit(bend, u, KR);
  const nb = norm3(b[0], b[1], b[2]), nr = norm3(r[0], r[1], r[2]);
  if (!(nb > 1e-6 * reach && nr > 1e-6 * reach && reach > EPS)) return;
  for (let i = 0; i < 3; i++) { b[i] = b[i] / nb; r[i] = r[i] / nr; } // unit bend now, unit reference
  // the angle from b to r about u: b and r are unit and across u, so b . r and u . (b x r) are its
  // cosine and sine (ik.py takes atan2 of them and then cos and sin: the same up to rounding)
  const c = dot(b, r), s = dot(u, cross(b, r, KX)), x = KX, v = KB;
  for (let k = 1; k < n - 1; k++) {
    v[0] = Q[k * 3] - Q[0]; v[1] = Q[k * 3 + 1] - Q[1]; v[2] = Q[k * 3 + 2] - Q[2];
    cross(u, v, x);
    const av = dot(u, v);
    for (let i = 0; i < 3; i++) Q[k * 3 + i] = Q[i] + (v[i] * c + x[i] * s + u[i] * av * (1 - c));
  }
}

const SV = new Float64Array(3);

/**
 * The shortest rotation (3x3 row-major, into out) turning the direction of a onto that of b (ik.py
 * swing): I + K + K^2 / (1 + c), K the cross-product matrix of v = a x b (unit a, b), c = a . b;
 * written out term by term (the products with K's zero diagonal add nothing to the entries).
 */
export function swing(a: ArrayLike<number>, b: ArrayLike<number>, out: Float64Array): void {
  const na = norm3(a[0], a[1], a[2]), nb = norm3(b[0], b[1], b[2]);
  if (!(na > EPS && nb > EPS)) {
    out.fill(0);
    out[0] = 1; out[4] = 1; out[8] = 1;
    return;
  }
  const a0 = a[0] / na, a1 = a[1] / na, a2 = a[2] / na, b0 = b[0] / nb, b1 = b[1] / nb, b2 = b[2] / nb;
  const c = a0 * b0 + a1 * b1 + a2 * b2;
  if (c < -1 + 1e-9) { // opposite: a half turn about an axis across a
    const m = [Math.abs(a0), Math.abs(a1), Math.abs(a2)];
    const e = [0, 0, 0];
    e[m[0] <= m[1] && m[0] <= m[2] ? 0 : m[1] <= m[2] ? 1 : 2] = 1;
    const ax = cross([a0, a1, a2], e, SV), s = norm3(ax[0], ax[1], ax[2]);
    for (let r = 0; r < 3; r++) for (let q = 0; q < 3; q++) out[r * 3 + q] = 2 * (ax[r] / s) * (ax[q] / s) - (r === q ? 1 : 0);
    return;
  }
  const v0 = a1 * b2 - a2 * b1, v1 = a2 * b0 - a0 * b2, v2 = a0 * b1 - a1 * b0;
  const d = Math.max(1 + c, 1e-9);
  out[0] = 1 + (-v2 * v2 - v1 * v1) / d;
  out[1] = (0 - v2) + (v1 * v0) / d;
  out[2] = (0 + v1) + (v2 * v0) / d;
  out[3] = (0 + v2) + (v0 * v1) / d;
  out[4] = 1 + (-v2 * v2 - v0 * v0) / d;
  out[5] = (0 - v0) + (v2 * v1) / d;
  out[6] = (0 - v1) + (v0 * v2) / d;
  out[7] = (0 + v0) + (v1 * v2) / d;
  out[8] = 1 + (-v1 * v1 - v0 * v0) / d;
}

/** out[o..o+9) = A^T B for the 3x3 blocks at A[a..a+9) and B[b..b+9), term by term as matmul3 of the transpose. */
function mulTransposed(A: ArrayLike<number>, a: number, B: ArrayLike<number>, b: number, out: Float64Array, o: number): void {
  for (let r = 0; r < 3; r++) {
    const a0 = A[a + r], a1 = A[a + 3 + r], a2 = A[a + 6 + r];
    out[o + r * 3] = a0 * B[b] + a1 * B[b + 3] + a2 * B[b + 6];
    out[o + r * 3 + 1] = a0 * B[b + 1] + a1 * B[b + 4] + a2 * B[b + 7];
    out[o + r * 3 + 2] = a0 * B[b + 2] + a1 * B[b + 5] + a2 * B[b + 8];
  }
}

const G_ = new Float64Array(9), GK = new Float64Array(9), SW = new Float64Array(9), GN = new Float64Array(9);
const OLD = new Float64Array(3), NEW = new Float64Array(3);

/**
 * New local rotations (n, 3, 3) into out for the chain's joints so that they sit at the solved Q
 * (n, 3), each swung from its segment direction onto the solved one, and the last one's global
 * rotation is endGlob (ik.py chain_rotations). parentGlob: the top's parent's global rotation;
 * local: the chain's local rotations (n, 3, 3); childTrans: each joint's child's local translation (n - 1, 3);
 * parentOffset / endOffset / localOffset: where the two 3x3 matrices and the chain's n start in
 * parentGlob / endGlob / local (a pose's (F, J, 3, 3) for a chain of consecutive joints).
 */
export function chainRotations(parentGlob: ArrayLike<number>, local: ArrayLike<number>, childTrans: ArrayLike<number>,
  endGlob: ArrayLike<number>, Q: ArrayLike<number>, out: Float64Array, parentOffset = 0, endOffset = 0, localOffset = 0): void {
  const n = Q.length / 3, Gk = GK, S = SW;
  let G = G_, Gn = GN; // the global rotation above joint k, and joint k's once swung
  for (let i = 0; i < 9; i++) G[i] = parentGlob[parentOffset + i];
  for (let k = 0; k < n - 1; k++) {
    matmul3(G, 0, local, localOffset + k * 9, Gk, 0);
    const t0 = childTrans[k * 3], t1 = childTrans[k * 3 + 1], t2 = childTrans[k * 3 + 2];
    for (let r = 0; r < 3; r++) {
      OLD[r] = Gk[r * 3] * t0 + Gk[r * 3 + 1] * t1 + Gk[r * 3 + 2] * t2;
      NEW[r] = Q[(k + 1) * 3 + r] - Q[k * 3 + r];
    }
    swing(OLD, NEW, S);
    matmul3(S, 0, Gk, 0, Gn, 0);
    mulTransposed(G, 0, Gn, 0, out, k * 9);
    const swap = G; G = Gn; Gn = swap;
  }
  mulTransposed(G, 0, endGlob, endOffset, out, (n - 1) * 9);
}

/**
 * Inverse kinematics of one joint chain, one frame at a time: a port of trainer/motion/ik.py
 * (FABRIK, the bend kept, the new local rotations). A chain is n >= 2 joint positions Q (n, 3)
 * from its top Q[0] (fixed) to its end Q[n - 1], with segment lengths L (n - 1), file units.
 * Matrices are 3x3 row-major; everything is in place on Float64Arrays.
 */
import { matmul3 } from './rotations';

export const IK_ITERATIONS = 32;
export const IK_TOLERANCE = 1e-6;
const EPS = 1e-12;

function dist(a: ArrayLike<number>, i: number, b: ArrayLike<number>, j: number): number {
  const x = a[i] - b[j], y = a[i + 1] - b[j + 1], z = a[i + 2] - b[j + 2];
  return Math.sqrt(x * x + y * y + z * z);
}

/** Q[o..o+3) = Q[a] + (Q[o] - Q[a]) * length / |Q[o] - Q[a]| (the point at `length` from a toward o). */
function toward(Q: Float64Array, a: number, o: number, length: number): void {
  const s = length / Math.max(dist(Q, o, Q, a), EPS);
  for (let k = 0; k < 3; k++) Q[o + k] = Q[a + k] + (Q[o + k] - Q[a + k]) * s;
}

/** FABRIK from the pose Q (n, 3) toward target (3), the top kept (ik.py fabrik). */
export function fabrik(Q: Float64Array, L: ArrayLike<number>, target: ArrayLike<number>): void {
  const n = Q.length / 3;
  let total = 0;
  for (let k = 0; k < n - 1; k++) total += L[k];
  const tol = IK_TOLERANCE * total, top = [Q[0], Q[1], Q[2]];
  const d = dist(target, 0, top, 0);
  if (d >= total) {
    const s = 1 / Math.max(d, EPS);
    let reach = 0;
    for (let k = 1; k < n; k++) {
      reach += L[k - 1];
      for (let i = 0; i < 3; i++) Q[k * 3 + i] = top[i] + reach * ((target[i] - top[i]) * s);
    }
    return;
  }
  for (let it = 0; it < IK_ITERATIONS; it++) {
    if (!(dist(Q, (n - 1) * 3, target, 0) > tol)) break;
    for (let i = 0; i < 3; i++) Q[(n - 1) * 3 + i] = target[i];
    for (let k = n - 2; k >= 0; k--) toward(Q, (k + 1) * 3, k * 3, L[k]);
    for (let i = 0; i < 3; i++) Q[i] = top[i];
    for (let k = 0; k < n - 1; k++) toward(Q, k * 3, (k + 1) * 3, L[k]);
  }
}

function cross(a: ArrayLike<number>, b: ArrayLike<number>): number[] {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}

function dot(a: ArrayLike<number>, b: ArrayLike<number>): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/** The part of v across the unit direction u. */
export function acrossUnit(v: ArrayLike<number>, u: ArrayLike<number>): number[] {
  const s = dot(v, u);
  return [v[0] - s * u[0], v[1] - s * u[1], v[2] - s * u[2]];
}

/** Unit direction from Q's top to its end (zero-safe) and the distance. */
export function chainAxis(Q: ArrayLike<number>): { u: number[]; reach: number } {
  const n = Q.length / 3, e = (n - 1) * 3;
  const v = [Q[e] - Q[0], Q[e + 1] - Q[1], Q[e + 2] - Q[2]];
  const reach = Math.hypot(v[0], v[1], v[2]), s = 1 / Math.max(reach, EPS);
  return { u: [v[0] * s, v[1] * s, v[2] * s], reach };
}

/** Sum of the inner joints' offsets from the top of Q (n, 3). */
export function innerSum(Q: ArrayLike<number>): number[] {
  const n = Q.length / 3, b = [0, 0, 0];
  for (let k = 1; k < n - 1; k++) for (let i = 0; i < 3; i++) b[i] += Q[k * 3 + i] - Q[i];
  return b;
}

/** The solved chain twisted about its top-to-end line so that its bend points the way of `bend` (ik.py keep_bend). */
export function keepBend(Q: Float64Array, bend: ArrayLike<number>): void {
  const n = Q.length / 3;
  if (n < 3) return;
  const { u, reach } = chainAxis(Q);
  const b = acrossUnit(innerSum(Q), u), r = acrossUnit(bend, u);
  const nb = Math.hypot(b[0], b[1], b[2]), nr = Math.hypot(r[0], r[1], r[2]);
  if (!(nb > 1e-6 * reach && nr > 1e-6 * reach && reach > EPS)) return;
  const bh = b.map((v) => v / nb), rh = r.map((v) => v / nr);
  const angle = Math.atan2(dot(u, cross(bh, rh)), dot(bh, rh));
  const c = Math.cos(angle), s = Math.sin(angle);
  for (let k = 1; k < n - 1; k++) {
    const v = [Q[k * 3] - Q[0], Q[k * 3 + 1] - Q[1], Q[k * 3 + 2] - Q[2]];
    const x = cross(u, v), av = dot(u, v);
    for (let i = 0; i < 3; i++) Q[k * 3 + i] = Q[i] + (v[i] * c + x[i] * s + u[i] * av * (1 - c));
  }
}

/** The shortest rotation (3x3 row-major, into out) turning the direction of a onto that of b (ik.py swing). */
export function swing(a: ArrayLike<number>, b: ArrayLike<number>, out: Float64Array): void {
  const na = Math.hypot(a[0], a[1], a[2]), nb = Math.hypot(b[0], b[1], b[2]);
  out.fill(0);
  out[0] = 1; out[4] = 1; out[8] = 1;
  if (!(na > EPS && nb > EPS)) return;
  const ah = [a[0] / na, a[1] / na, a[2] / na], bh = [b[0] / nb, b[1] / nb, b[2] / nb];
  const c = dot(ah, bh);
  if (c < -1 + 1e-9) {
    const m = [Math.abs(ah[0]), Math.abs(ah[1]), Math.abs(ah[2])];
    const e = [0, 0, 0];
    e[m[0] <= m[1] && m[0] <= m[2] ? 0 : m[1] <= m[2] ? 1 : 2] = 1;
    const ax = cross(ah, e), s = Math.hypot(ax[0], ax[1], ax[2]);
    for (let r = 0; r < 3; r++) for (let q = 0; q < 3; q++) out[r * 3 + q] = 2 * (ax[r] / s) * (ax[q] / s) - (r === q ? 1 : 0);
    return;
  }
  const v = cross(ah, bh);
  const K = [0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0];
  const d = Math.max(1 + c, 1e-9);
  for (let r = 0; r < 3; r++) {
    for (let q = 0; q < 3; q++) {
      const kk = K[r * 3] * K[q] + K[r * 3 + 1] * K[3 + q] + K[r * 3 + 2] * K[6 + q];
      out[r * 3 + q] = (r === q ? 1 : 0) + K[r * 3 + q] + kk / d;
    }
  }
}

function transposeInto(A: ArrayLike<number>, a: number, out: Float64Array): void {
  for (let r = 0; r < 3; r++) for (let q = 0; q < 3; q++) out[r * 3 + q] = A[a + q * 3 + r];
}

/**
 * New local rotations (n, 3, 3) into out for the chain's joints so that they sit at the solved Q
 * (n, 3), each swung from its segment direction onto the solved one, and the last one's global
 * rotation is endGlob (ik.py chain_rotations). parentGlob: the top's parent's global rotation;
 * local: the chain's local rotations (n, 3, 3); childTrans: each joint's child's local translation (n - 1, 3);
 * parentOffset / endOffset: where the two 3x3 matrices start in parentGlob / endGlob.
 */
const G_ = new Float64Array(9), GK = new Float64Array(9), SW = new Float64Array(9), GN = new Float64Array(9), GT = new Float64Array(9);
const OLD = [0, 0, 0], NEW = [0, 0, 0];

export function chainRotations(parentGlob: ArrayLike<number>, local: ArrayLike<number>, childTrans: ArrayLike<number>,
  endGlob: ArrayLike<number>, Q: ArrayLike<number>, out: Float64Array, parentOffset = 0, endOffset = 0): void {
  const n = Q.length / 3, G = G_, Gk = GK, S = SW, Gn = GN, Gt = GT;
  for (let i = 0; i < 9; i++) G[i] = parentGlob[parentOffset + i];
  for (let k = 0; k < n - 1; k++) {
    matmul3(G, 0, local, k * 9, Gk, 0);
    const t0 = childTrans[k * 3], t1 = childTrans[k * 3 + 1], t2 = childTrans[k * 3 + 2];
    for (let r = 0; r < 3; r++) {
      OLD[r] = Gk[r * 3] * t0 + Gk[r * 3 + 1] * t1 + Gk[r * 3 + 2] * t2;
      NEW[r] = Q[(k + 1) * 3 + r] - Q[k * 3 + r];
    }
    swing(OLD, NEW, S);
    matmul3(S, 0, Gk, 0, Gn, 0);
    transposeInto(G, 0, Gt);
    matmul3(Gt, 0, Gn, 0, out, k * 9);
    G.set(Gn);
  }
  transposeInto(G, 0, Gt);
  matmul3(Gt, 0, endGlob, endOffset, out, (n - 1) * 9);
}

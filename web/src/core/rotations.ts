/**
 * Batched rotation conversions on flat Float64Arrays, a port of trainer/motion/rotations.py.
 *
 * - Matrices are 3x3, row-major, 9 numbers each, acting on column vectors: v_parent = R v_child.
 * - Euler angles are in degrees. `order` lists the axes in channel order: "ZXY" means
 *   R = Rz(a0) Rx(a1) Ry(a2) (intrinsic rotations).
 * - Quaternions are (w, x, y, z), unit length.
 * - 6D is the first two matrix columns, (R00, R10, R20, R01, R11, R21) (Zhou et al. 2019).
 * Every batched function takes N items laid out back to back, e.g. (N, 3) angles -> (N, 3, 3)
 * matrices, and writes into `out` when given (no allocation) or a new array.
 */

export const AXES = 'XYZ';
const DEG = 180.0 / Math.PI; // numpy's degrees() multiplies by this
const RAD = Math.PI / 180.0; // numpy's radians() multiplies by this

type Num = ArrayLike<number>;

/** Python's round(): halves go to the even neighbour. */
export function roundHalfEven(x: number): number {
  const r = Math.round(x);
  return Math.abs(x % 1) === 0.5 && r % 2 !== 0 ? r - 1 : r;
}

/** Rotation by `angle` radians about coordinate axis 0, 1 or 2, written to out[o .. o+9). */
export function axis_angle_matrix(axis: number, angle: number, out: Float64Array = new Float64Array(9), o = 0): Float64Array {
  const c = Math.cos(angle), s = Math.sin(angle);
  const i = (axis + 1) % 3, j = (axis + 2) % 3;
  out.fill(0, o, o + 9);
  out[o + axis * 4] = 1;
  out[o + i * 4] = c;
  out[o + j * 4] = c;
  out[o + i * 3 + j] = -s;
  out[o + j * 3 + i] = s;
  return out;
}

/** C = A B for 3x3 row-major blocks at offsets; C may not alias A or B. */
export function matmul3(A: Num, a: number, B: Num, b: number, C: Float64Array, c: number): void {
  for (let r = 0; r < 3; r++) {
    const a0 = A[a + r * 3], a1 = A[a + r * 3 + 1], a2 = A[a + r * 3 + 2];
    C[c + r * 3] = a0 * B[b] + a1 * B[b + 3] + a2 * B[b + 6];
    C[c + r * 3 + 1] = a0 * B[b + 1] + a1 * B[b + 4] + a2 * B[b + 7];
    C[c + r * 3 + 2] = a0 * B[b + 2] + a1 * B[b + 5] + a2 * B[b + 8];
  }
}

function axisIndex(ch: string, order: string): number {
  const a = AXES.indexOf(ch);
  if (a < 0 || ch.length !== 1) throw new Error(`rotation order must use the axes X, Y, Z, got ${JSON.stringify(order)}`);
  return a;
}

/** M <- M Ra(angle) in place for the 3x3 block at M[o..o+9): columns i, j of M mix, column `axis` stays. */
function postRotate(M: Float64Array, o: number, axis: number, angle: number): void {
  const c = Math.cos(angle), s = Math.sin(angle);
  const i = (axis + 1) % 3, j = (axis + 2) % 3;
  for (let r = 0; r < 3; r++) {
    const mi = M[o + r * 3 + i], mj = M[o + r * 3 + j];
    M[o + r * 3 + i] = c * mi + s * mj;
    M[o + r * 3 + j] = c * mj - s * mi;
  }
}

/** (N, n) degrees -> (N, 3, 3), n = order.length from 1 to 3. */
export function euler_to_matrix(anglesDeg: Num, order: string, out?: Float64Array): Float64Array {
  const n = order.length;
  const N = Math.floor(anglesDeg.length / n);
  const R = out ?? new Float64Array(N * 9);
  const a0 = axisIndex(order[0], order), a1 = n > 1 ? axisIndex(order[1], order) : 0, a2 = n > 2 ? axisIndex(order[2], order) : 0;
  for (let f = 0; f < N; f++) {
    axis_angle_matrix(a0, anglesDeg[f * n] * RAD, R, f * 9);
    if (n > 1) postRotate(R, f * 9, a1, anglesDeg[f * n + 1] * RAD);
    if (n > 2) postRotate(R, f * 9, a2, anglesDeg[f * n + 2] * RAD);
  }
  return R;
}

/** Axis indices (i, j, k) of a three-axis order and the sign +1 for the cyclic orders XYZ, YZX, ZXY. */
function orderIndices(order: string): [number, number, number, number] {
  if (order.length !== 3 || new Set(order).size !== 3 || [...order].some((c) => !AXES.includes(c))) {
    throw new Error(`rotation order must be three distinct axes of XYZ, got ${JSON.stringify(order)}`);
  }
  const i = AXES.indexOf(order[0]), j = AXES.indexOf(order[1]), k = AXES.indexOf(order[2]);
  const sign = (((j - i) % 3) + 3) % 3 === 1 ? 1 : -1;
  return [i, j, k, sign];
}

/** One matrix at R[r..r+9) -> degrees (a, b, c) at out[o..o+3), the middle angle in [-90, 90]. */
function eulerOne(R: Num, r: number, i: number, j: number, k: number, s: number, out: Float64Array, o: number): void {
  const sb = Math.min(1, Math.max(-1, s * R[r + i * 3 + k]));
  const b = Math.asin(sb);
  const cb = Math.sqrt(R[r + i * 4] ** 2 + R[r + i * 3 + j] ** 2);
  let a: number, c: number;
  if (cb < 1e-9) {
    a = Math.atan2(s * R[r + k * 3 + j], R[r + j * 4]);
    c = 0;
  } else {
    a = Math.atan2(-s * R[r + j * 3 + k], R[r + k * 4]);
    c = Math.atan2(-s * R[r + i * 3 + j], R[r + i * 4]);
  }
  out[o] = a * DEG;
  out[o + 1] = b * DEG;
  out[o + 2] = c * DEG;
}

/** (N, 3, 3) -> (N, 3) degrees, the middle angle in [-90, 90]. */
export function matrix_to_euler(R: Num, order: string, out?: Float64Array): Float64Array {
  const [i, j, k, s] = orderIndices(order);
  const N = Math.floor(R.length / 9);
  const E = out ?? new Float64Array(N * 3);
  for (let f = 0; f < N; f++) eulerOne(R, f * 9, i, j, k, s, E, f * 3);
  return E;
}

/**
 * (F, 3, 3) -> (F, 3) degrees that change smoothly from frame to frame.
 *
 * Each frame takes, of the two Euler solutions (a, b, c) and (a+180, 180-b, c+180), each shifted
 * by multiples of 360, the one nearest the previous frame. Near gimbal lock the third angle keeps
 * its previous value. `first` (3) picks the branch of frame 0 (default: the principal one).
 */
export function matrix_to_euler_continuous(R: Num, order: string, first?: Num, out?: Float64Array): Float64Array {
  const [i, j, k, s] = orderIndices(order);
  const F = Math.floor(R.length / 9);
  const E = out ?? new Float64Array(F * 3);
  if (F === 0) return E;
  const e1 = new Float64Array(3), cand = new Float64Array(6), Rk = new Float64Array(9), Rp = new Float64Array(9);
  const prev = new Float64Array(3);
  if (first) prev.set([first[0], first[1], first[2]]);
  else eulerOne(R, 0, i, j, k, s, prev, 0);
  for (let f = 0; f < F; f++) {
    eulerOne(R, f * 9, i, j, k, s, e1, 0);
    const cb = Math.cos(e1[1] * RAD);
    let nc: number;
    if (Math.abs(cb) < 1e-6 && f > 0) {
      // Gimbal lock: only a +/- c is defined; keep c and solve a from R Rk(-c).
      const c = prev[2];
      axis_angle_matrix(k, -c * RAD, Rk, 0);
      matmul3(R, f * 9, Rk, 0, Rp, 0);
      cand[0] = Math.atan2(s * Rp[k * 3 + j], Rp[j * 4]) * DEG;
      cand[1] = e1[1];
      cand[2] = c;
      nc = 1;
    } else {
      cand[0] = e1[0]; cand[1] = e1[1]; cand[2] = e1[2];
      cand[3] = e1[0] + 180; cand[4] = 180 - e1[1]; cand[5] = e1[2] + 180;
      nc = 2;
    }
    let bestD = Infinity, best = 0;
    for (let n = 0; n < nc; n++) {
      let d = 0;
      for (let q = 0; q < 3; q++) {
        const v = cand[n * 3 + q];
        const u = v - 360 * roundHalfEven((v - prev[q]) / 360);
        cand[n * 3 + q] = u;
        d += (u - prev[q]) ** 2;
      }
      if (d < bestD) { bestD = d; best = n; }
    }
    for (let q = 0; q < 3; q++) {
      E[f * 3 + q] = cand[best * 3 + q];
      prev[q] = cand[best * 3 + q];
    }
  }
  return E;
}

/** (N, 3, 3) -> (N, 4) unit (w, x, y, z) with w >= 0. */
export function matrix_to_quat(R: Num, out?: Float64Array): Float64Array {
  const N = Math.floor(R.length / 9);
  const Q = out ?? new Float64Array(N * 4);
  const t = [0, 0, 0, 0];
  for (let f = 0; f < N; f++) {
    const o = f * 9;
    const m00 = R[o], m01 = R[o + 1], m02 = R[o + 2];
    const m10 = R[o + 3], m11 = R[o + 4], m12 = R[o + 5];
    const m20 = R[o + 6], m21 = R[o + 7], m22 = R[o + 8];
    // Four candidate forms; use the numerically largest (the first on ties, like argmax).
    t[0] = 1 + m00 + m11 + m22; t[1] = 1 + m00 - m11 - m22; t[2] = 1 - m00 + m11 - m22; t[3] = 1 - m00 - m11 + m22;
    let best = 0;
    for (let n = 1; n < 4; n++) if (t[n] > t[best]) best = n;
    const r = Math.sqrt(Math.max(t[best], 1e-300));
    const h = 0.5 / r;
    let w: number, x: number, y: number, z: number;
    if (best === 0) { w = 0.5 * r; x = (m21 - m12) * h; y = (m02 - m20) * h; z = (m10 - m01) * h; }
    else if (best === 1) { w = (m21 - m12) * h; x = 0.5 * r; y = (m01 + m10) * h; z = (m02 + m20) * h; }
    else if (best === 2) { w = (m02 - m20) * h; x = (m01 + m10) * h; y = 0.5 * r; z = (m12 + m21) * h; }
    else { w = (m10 - m01) * h; x = (m02 + m20) * h; y = (m12 + m21) * h; z = 0.5 * r; }
    let n = Math.sqrt(w * w + x * x + y * y + z * z);
    if (w < 0) n = -n;
    Q[f * 4] = w / n; Q[f * 4 + 1] = x / n; Q[f * 4 + 2] = y / n; Q[f * 4 + 3] = z / n;
  }
  return Q;
}

/** (N, 4) (w, x, y, z), normalized first -> (N, 3, 3). */
export function quat_to_matrix(q: Num, out?: Float64Array): Float64Array {
  const N = Math.floor(q.length / 4);
  const R = out ?? new Float64Array(N * 9);
  for (let f = 0; f < N; f++) {
    let w = q[f * 4], x = q[f * 4 + 1], y = q[f * 4 + 2], z = q[f * 4 + 3];
    const n = Math.max(Math.sqrt(w * w + x * x + y * y + z * z), 1e-12);
    w /= n; x /= n; y /= n; z /= n;
    const o = f * 9;
    R[o] = 1 - 2 * (y * y + z * z); R[o + 1] = 2 * (x * y - w * z); R[o + 2] = 2 * (x * z + w * y);
    R[o + 3] = 2 * (x * y + w * z); R[o + 4] = 1 - 2 * (x * x + z * z); R[o + 5] = 2 * (y * z - w * x);
    R[o + 6] = 2 * (x * z - w * y); R[o + 7] = 2 * (y * z + w * x); R[o + 8] = 1 - 2 * (x * x + y * y);
  }
  return R;
}

/** Flip signs in place so consecutive quaternions of a (F, 4) track have a non-negative dot product. */
export function quat_continuous(q: Float64Array): Float64Array {
  for (let f = 1; f * 4 < q.length; f++) {
    const a = f * 4, b = a - 4;
    if (q[a] * q[b] + q[a + 1] * q[b + 1] + q[a + 2] * q[b + 2] + q[a + 3] * q[b + 3] < 0) {
      for (let c = 0; c < 4; c++) q[a + c] = -q[a + c];
    }
  }
  return q;
}

/** (N, 3, 3) -> (N, 6): column 0 then column 1. */
export function matrix_to_6d(R: Num, out?: Float64Array): Float64Array {
  const N = Math.floor(R.length / 9);
  const D = out ?? new Float64Array(N * 6);
  for (let f = 0; f < N; f++) {
    for (let r = 0; r < 3; r++) {
      D[f * 6 + r] = R[f * 9 + r * 3];
      D[f * 6 + 3 + r] = R[f * 9 + r * 3 + 1];
    }
  }
  return D;
}

/** One 6D vector at d[i..i+6) -> rotation at out[o..o+9) by Gram-Schmidt on the two columns. */
export function sixdOne(d: Num, i: number, out: Float64Array, o: number): void {
  let a1x = d[i], a1y = d[i + 1], a1z = d[i + 2];
  let a2x = d[i + 3], a2y = d[i + 4], a2z = d[i + 5];
  const n1 = Math.max(Math.sqrt(a1x * a1x + a1y * a1y + a1z * a1z), 1e-12);
  a1x /= n1; a1y /= n1; a1z /= n1;
  const dot = a1x * a2x + a1y * a2y + a1z * a2z;
  a2x -= dot * a1x; a2y -= dot * a1y; a2z -= dot * a1z;
  const n2 = Math.max(Math.sqrt(a2x * a2x + a2y * a2y + a2z * a2z), 1e-12);
  a2x /= n2; a2y /= n2; a2z /= n2;
  const b3x = a1y * a2z - a1z * a2y, b3y = a1z * a2x - a1x * a2z, b3z = a1x * a2y - a1y * a2x;
  out[o] = a1x; out[o + 1] = a2x; out[o + 2] = b3x;
  out[o + 3] = a1y; out[o + 4] = a2y; out[o + 5] = b3y;
  out[o + 6] = a1z; out[o + 7] = a2z; out[o + 8] = b3z;
}

/** (N, 6) -> (N, 3, 3) by Gram-Schmidt on the two columns. */
export function sixd_to_matrix(d6: Num, out?: Float64Array): Float64Array {
  const N = Math.floor(d6.length / 6);
  const R = out ?? new Float64Array(N * 9);
  for (let f = 0; f < N; f++) sixdOne(d6, f * 6, R, f * 9);
  return R;
}

import { describe, expect, it } from 'vitest';
import {
  axis_angle_matrix, euler_to_matrix, matmul3, matrix_to_6d, matrix_to_euler, matrix_to_euler_continuous,
  matrix_to_quat, quat_continuous, quat_to_matrix, roundHalfEven, sixd_to_matrix,
} from '../../web/src/core';
import { expectClose, flat, goldenSuite } from './util';

const ORDERS = ['XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY', 'ZYX'];

/** A deterministic spread of angles (degrees), the middle one inside (-90, 90). */
function someAngles(n: number): Float64Array {
  const a = new Float64Array(n * 3);
  for (let i = 0; i < n; i++) {
    a[i * 3] = ((i * 137.5) % 360) - 180;
    a[i * 3 + 1] = ((i * 61.3) % 178) - 89;
    a[i * 3 + 2] = ((i * 97.1) % 360) - 180;
  }
  return a;
}

describe('rotations: closed forms', () => {
  it('axis_angle_matrix turns each axis a quarter turn the right-handed way', () => {
    const Rz = axis_angle_matrix(2, Math.PI / 2); // x -> y
    expectClose([Rz[0], Rz[3], Rz[6]], [0, 1, 0], 1e-15, 'Rz(90) x');
    const Rx = axis_angle_matrix(0, Math.PI / 2); // y -> z
    expectClose([Rx[1], Rx[4], Rx[7]], [0, 0, 1], 1e-15, 'Rx(90) y');
    const Ry = axis_angle_matrix(1, Math.PI / 2); // z -> x
    expectClose([Ry[2], Ry[5], Ry[8]], [1, 0, 0], 1e-15, 'Ry(90) z');
  });

  it('euler_to_matrix is the product in channel order (intrinsic)', () => {
    const R = euler_to_matrix([30, 45, 60], 'ZXY');
    const want = new Float64Array(9), tmp = new Float64Array(9);
    matmul3(axis_angle_matrix(2, Math.PI / 6), 0, axis_angle_matrix(0, Math.PI / 4), 0, tmp, 0);
    matmul3(tmp, 0, axis_angle_matrix(1, Math.PI / 3), 0, want, 0);
    expectClose(R, want, 1e-15, 'ZXY');
    // A single-axis order is just that axis.
    expectClose(euler_to_matrix([90], 'Y'), axis_angle_matrix(1, Math.PI / 2), 1e-15, 'Y');
  });

  it('matrix_to_euler inverts euler_to_matrix for every order', () => {
    const a = someAngles(40);
    for (const order of ORDERS) {
      const back = matrix_to_euler(euler_to_matrix(a, order), order);
      expectClose(back, a, 1e-9, order);
    }
  });

  it('matrix_to_euler at gimbal lock still gives a rotation that reproduces the matrix', () => {
    for (const order of ORDERS) {
      const R = euler_to_matrix([25, 90, -40], order);
      expectClose(euler_to_matrix(matrix_to_euler(R, order), order), R, 1e-9, order);
    }
  });

  it('quaternions: a known value, the round trip and w >= 0', () => {
    const q = matrix_to_quat(axis_angle_matrix(2, Math.PI / 2));
    expectClose(q, [Math.SQRT1_2, 0, 0, Math.SQRT1_2], 1e-15, 'Rz(90)');
    const R = euler_to_matrix(someAngles(30), 'YXZ');
    const Q = matrix_to_quat(R);
    for (let i = 0; i < 30; i++) expect(Q[i * 4]).toBeGreaterThanOrEqual(0);
    expectClose(quat_to_matrix(Q), R, 1e-12, 'quat round trip');
    // Half turns (trace -1) take the other branches of matrix_to_quat.
    for (let axis = 0; axis < 3; axis++) {
      const H = axis_angle_matrix(axis, Math.PI);
      expectClose(quat_to_matrix(matrix_to_quat(H)), H, 1e-12, `half turn ${axis}`);
    }
  });

  it('quat_to_matrix normalizes its input', () => {
    expectClose(quat_to_matrix([2, 0, 0, 2]), axis_angle_matrix(2, Math.PI / 2), 1e-15, 'scaled quaternion');
  });

  it('quat_continuous flips to keep consecutive dot products >= 0', () => {
    const q = new Float64Array([1, 0, 0, 0, -0.99, -0.1, 0, 0, 0.98, 0.2, 0, 0]);
    quat_continuous(q);
    expectClose(q, [1, 0, 0, 0, 0.99, 0.1, 0, 0, 0.98, 0.2, 0, 0], 0, 'flipped');
  });

  it('6D: first two columns, Gram-Schmidt back', () => {
    const R = euler_to_matrix(someAngles(20), 'XZY');
    const d = matrix_to_6d(R);
    expectClose([d[0], d[1], d[2], d[3], d[4], d[5]], [R[0], R[3], R[6], R[1], R[4], R[7]], 0, 'columns');
    expectClose(sixd_to_matrix(d), R, 1e-12, '6D round trip');
    // Non-orthonormal input becomes the nearest rotation of its first column and plane.
    const M = sixd_to_matrix([2, 0, 0, 1, 3, 0]);
    expectClose(M, [1, 0, 0, 0, 1, 0, 0, 0, 1], 1e-15, 'Gram-Schmidt');
  });

  it('matrix_to_euler_continuous never jumps where the principal angles wrap', () => {
    // A spin about Y through 180 degrees, and a tilt through the lock of ZXY (X = 90).
    const F = 60;
    const a = new Float64Array(F * 3);
    for (let f = 0; f < F; f++) { a[f * 3] = 10; a[f * 3 + 1] = 60 + f * 1.5; a[f * 3 + 2] = 150 + f * 3; }
    for (const order of ['ZXY', 'XYZ']) {
      const R = euler_to_matrix(a, order);
      const e = matrix_to_euler_continuous(R, order);
      expectClose(euler_to_matrix(e, order), R, 1e-9, `${order} reproduces the rotations`);
      for (let f = 1; f < F; f++) {
        for (let k = 0; k < 3; k++) expect(Math.abs(e[f * 3 + k] - e[(f - 1) * 3 + k])).toBeLessThan(20);
      }
    }
  });

  it('roundHalfEven rounds halves to even like Python', () => {
    expect([0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 2.4, -2.6].map(roundHalfEven)).toEqual([0, 2, 2, -0, -2, -2, 2, -3]);
  });
});

goldenSuite('rotations.json', (doc) => {
  it('covers all six orders', () => {
    expect(doc.cases.map((c: any) => c.order).sort()).toEqual([...ORDERS].sort());
  });
  for (const c of doc.cases as any[]) {
    it(`order ${c.order}: matrix, quaternion, 6D, Euler back`, () => {
      const R = euler_to_matrix(flat(c.euler), c.order);
      expectClose(R, flat(c.matrix), 1e-9, 'matrix');
      expectClose(matrix_to_quat(R), flat(c.quaternion), 1e-9, 'quaternion');
      expectClose(matrix_to_6d(R), flat(c.sixd), 1e-9, '6D');
      expectClose(matrix_to_euler(flat(c.matrix), c.order), flat(c.euler_back), 1e-6, 'euler_back');
      expectClose(quat_to_matrix(flat(c.quaternion)), flat(c.matrix), 1e-9, 'quat_to_matrix');
      expectClose(sixd_to_matrix(flat(c.sixd)), flat(c.matrix), 1e-9, 'sixd_to_matrix');
    });
  }
});

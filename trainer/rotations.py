"""Batched rotation conversions in numpy (float64): Euler <-> matrix <-> quaternion <-> 6D.

- Matrices act on column vectors: v_parent = R @ v_child.
- Euler angles are in degrees. `order` lists the axes in the order the BVH channels name them;
  "ZXY" means R = Rz(a[..., 0]) @ Rx(a[..., 1]) @ Ry(a[..., 2]) (scipy's intrinsic "ZXY").
- Quaternions are (w, x, y, z), unit length.
- 6D is the first two columns of the matrix, (R00, R10, R20, R01, R11, R21) (Zhou et al. 2019);
  sixd_to_matrix turns any 6 numbers back into a rotation by Gram-Schmidt.
Every function takes arrays of any leading shape (...).
"""
from __future__ import annotations

import numpy as np

AXES = "XYZ"


def axis_angle_matrix(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation by `angle` radians about coordinate axis 0, 1 or 2; (...,) -> (..., 3, 3)."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def euler_to_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """(..., len(order)) degrees -> (..., 3, 3). Any number of axes from 1 to 3."""
    a = np.radians(np.asarray(angles_deg, dtype=np.float64))
    out = axis_angle_matrix(AXES.index(order[0]), a[..., 0])
    for k in range(1, len(order)):
        out = out @ axis_angle_matrix(AXES.index(order[k]), a[..., k])
    return out


def _order_indices(order: str) -> tuple[int, int, int, float]:
    if len(order) != 3 or len(set(order)) != 3 or any(c not in AXES for c in order):
        raise ValueError(f"rotation order must be three distinct axes of XYZ, got {order!r}")
    i, j, k = (AXES.index(c) for c in order)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for the cyclic orders XYZ, YZX, ZXY
    return i, j, k, sign


def matrix_to_euler(R: np.ndarray, order: str) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) degrees, the middle angle in [-90, 90]."""
    i, j, k, s = _order_indices(order)
    R = np.asarray(R, dtype=np.float64)
    sb = np.clip(s * R[..., i, k], -1.0, 1.0)
    b = np.arcsin(sb)
    cb = np.sqrt(R[..., i, i] ** 2 + R[..., i, j] ** 2)
    a = np.arctan2(-s * R[..., j, k], R[..., k, k])
    c = np.arctan2(-s * R[..., i, j], R[..., i, i])
    lock = cb < 1e-9
    if np.any(lock):
        a_lock = np.arctan2(s * R[..., k, j], R[..., j, j])
        a = np.where(lock, a_lock, a)
        c = np.where(lock, 0.0, c)
    return np.degrees(np.stack([a, b, c], axis=-1))


def _unwrap_to(angle: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Add multiples of 360 degrees to `angle` to bring it nearest to `ref`."""
    return angle - 360.0 * np.round((angle - ref) / 360.0)


def matrix_to_euler_continuous(R: np.ndarray, order: str, first: np.ndarray | None = None) -> np.ndarray:
    """(F, 3, 3) -> (F, 3) degrees that change smoothly from frame to frame.

    Each frame takes, of the two Euler solutions (a, b, c) and (a+180, 180-b, c+180), each shifted
    by multiples of 360, the one nearest the previous frame. Near gimbal lock the third angle keeps
    its previous value. `first` (3,) picks the branch of frame 0 (default: the principal one).
    """
    i, j, k, s = _order_indices(order)
    R = np.asarray(R, dtype=np.float64)
    base = matrix_to_euler(R, order)
    out = np.empty_like(base)
    prev = base[0] if first is None else np.asarray(first, dtype=np.float64)
    for f in range(R.shape[0]):
        e1 = base[f]
        cb = np.cos(np.radians(e1[1]))
        if abs(cb) < 1e-6 and f > 0:
            # Gimbal lock: only a +/- c is defined; keep c and solve a from R @ Rk(-c).
            c = prev[2]
            Rp = R[f] @ axis_angle_matrix(k, np.radians(-c))
            a = np.degrees(np.arctan2(s * Rp[k, j], Rp[j, j]))
            cand = [np.array([a, e1[1], c])]
        else:
            e2 = np.array([e1[0] + 180.0, 180.0 - e1[1], e1[2] + 180.0])
            cand = [e1, e2]
        best, best_d = None, np.inf
        for e in cand:
            e = _unwrap_to(e, prev)
            d = float(np.sum((e - prev) ** 2))
            if d < best_d:
                best, best_d = e, d
        out[f] = best
        prev = best
    return out


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 4) unit (w, x, y, z) with w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Four candidate forms; use the numerically largest for each element.
    t = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    best = np.argmax(t, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    r = np.sqrt(np.maximum(np.take_along_axis(t, best[..., None], -1)[..., 0], 1e-300))
    h = 0.5 / r
    w_ = [0.5 * r, (R[..., 2, 1] - R[..., 1, 2]) * h, (R[..., 0, 2] - R[..., 2, 0]) * h, (R[..., 1, 0] - R[..., 0, 1]) * h]
    x_ = [(R[..., 2, 1] - R[..., 1, 2]) * h, 0.5 * r, (R[..., 0, 1] + R[..., 1, 0]) * h, (R[..., 0, 2] + R[..., 2, 0]) * h]
    y_ = [(R[..., 0, 2] - R[..., 2, 0]) * h, (R[..., 0, 1] + R[..., 1, 0]) * h, 0.5 * r, (R[..., 1, 2] + R[..., 2, 1]) * h]
    z_ = [(R[..., 1, 0] - R[..., 0, 1]) * h, (R[..., 0, 2] + R[..., 2, 0]) * h, (R[..., 1, 2] + R[..., 2, 1]) * h, 0.5 * r]
    for n, comp in enumerate((w_, x_, y_, z_)):
        q[..., n] = np.choose(best, comp)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) (w, x, y, z), normalized first -> (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def quat_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along `axis` (time) so consecutive quaternions have a non-negative dot product."""
    q = np.moveaxis(np.array(q, dtype=np.float64), axis, 0)
    for f in range(1, q.shape[0]):
        flip = np.sum(q[f] * q[f - 1], axis=-1, keepdims=True) < 0
        q[f] = np.where(flip, -q[f], q[f])
    return np.moveaxis(q, 0, axis)


def quat_slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical interpolation, (..., 4) x (..., 4) x (...,) -> (..., 4), along the shorter arc."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)[..., None]
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-8
    w0 = np.where(small, 1 - u, np.sin((1 - u) * theta) / np.where(small, 1, sin_t))
    w1 = np.where(small, u, np.sin(u * theta) / np.where(small, 1, sin_t))
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def matrix_to_6d(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): column 0 then column 1."""
    R = np.asarray(R, dtype=np.float64)
    return np.concatenate([R[..., :, 0], R[..., :, 1]], axis=-1)


def sixd_to_matrix(d6: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt on the two columns."""
    d6 = np.asarray(d6, dtype=np.float64)
    a1, a2 = d6[..., 0:3], d6[..., 3:6]
    b1 = a1 / np.maximum(np.linalg.norm(a1, axis=-1, keepdims=True), 1e-12)
    a2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = a2 / np.maximum(np.linalg.norm(a2, axis=-1, keepdims=True), 1e-12)
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)

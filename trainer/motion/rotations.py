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


def _other_solution(e: np.ndarray) -> np.ndarray:
    """(..., 3) -> the second Euler solution of the same rotation, (a+180, 180-b, c+180)."""
    return np.stack([e[..., 0] + 180.0, 180.0 - e[..., 1], e[..., 2] + 180.0], axis=-1)


def _wrapped_sq_distance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(..., 3) x (..., 3) -> (...,) squared distance with each angle difference wrapped to [-180, 180]."""
    d = _unwrap_to(x - y, 0.0)
    return np.sum(d * d, axis=-1)


def _unwrap_chain(sel: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """(n, 3) angles shifted by multiples of 360 so that each is nearest the one before it, the
    first nearest `prev` (3,): the same as unwrapping frame by frame, in one pass."""
    steps = np.diff(np.concatenate([prev[None], sel], axis=0), axis=0)
    return sel - 360.0 * np.cumsum(np.round(steps / 360.0), axis=0)


def matrix_to_euler_continuous(R: np.ndarray, order: str, first: np.ndarray | None = None) -> np.ndarray:
    """(F, 3, 3) -> (F, 3) degrees that change smoothly from frame to frame.

    Each frame takes, of the two Euler solutions (a, b, c) and (a+180, 180-b, c+180), each shifted
    by multiples of 360, the one nearest the previous frame. Near gimbal lock (|cos b| < 1e-6, not
    on frame 0) the third angle keeps its previous value and the first is solved from it. `first`
    (3,) picks the branch of frame 0 (default: the principal one).

    Vectorized: the squared wrapped distance is unchanged when both frames switch solution, so
    whether frame f switches relative to frame f-1 depends only on their principal solutions; the
    branch is a running parity of those switches. Runs of gimbal-locked frames, which depend on the
    angle chosen before them, are handled one run at a time.
    """
    i, j, k, s = _order_indices(order)
    R = np.asarray(R, dtype=np.float64)
    base = matrix_to_euler(R, order)
    F = base.shape[0]
    out = np.empty_like(base)
    if F == 0:
        return out
    lock = np.abs(np.cos(np.radians(base[:, 1]))) < 1e-6
    lock[0] = False
    prev = base[0] if first is None else np.asarray(first, dtype=np.float64).reshape(3)
    edges = np.flatnonzero(np.diff(lock.astype(np.int8))) + 1
    for a, b in zip(np.concatenate([[0], edges]), np.concatenate([edges, [F]])):
        e = base[a:b]
        if lock[a]:
            # Gimbal lock: only a +/- c is defined; keep c and solve a from R @ Rk(-c).
            c = prev[2]
            Rp = R[a:b] @ axis_angle_matrix(k, np.radians(-c))
            first_angle = np.degrees(np.arctan2(s * Rp[:, k, j], Rp[:, j, j]))
            sel = np.stack([first_angle, e[:, 1], np.full(b - a, c)], axis=-1)
        else:
            o = _other_solution(e)
            # Frame a compares with the angle chosen before it (absolute); later frames with the
            # principal solution of their predecessor (relative), hence the running parity.
            ref = np.concatenate([prev[None], e[:-1]], axis=0)
            switch = _wrapped_sq_distance(o, ref) < _wrapped_sq_distance(e, ref)
            branch = (np.cumsum(switch) % 2).astype(bool)
            sel = np.where(branch[:, None], o, e)
        out[a:b] = _unwrap_chain(sel, prev)
        prev = out[b - 1]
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
    """Flip signs along `axis` (time) so consecutive quaternions have a non-negative dot product.

    Frame 0 keeps its sign; frame f is flipped when an odd number of the dot products between
    consecutive input frames up to f are negative (one pass, no loop over frames)."""
    q = np.moveaxis(np.array(q, dtype=np.float64), axis, 0)
    if q.shape[0] > 1:
        neg = np.sum(q[1:] * q[:-1], axis=-1, keepdims=True) < 0
        flip = np.concatenate([np.zeros_like(neg[:1]), np.cumsum(neg, axis=0) % 2 == 1], axis=0)
        q = np.where(flip, -q, q)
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

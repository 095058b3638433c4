"""Inverse kinematics of one joint chain, batched over frames: FABRIK, the bend kept, and the new
local rotations. web/src/core/ik.ts is the same code in TypeScript (shared/FOOTLOCK.md).

A chain is n >= 2 joint positions Q (F, n, 3) from its top Q[:, 0] (fixed) to its end Q[:, -1],
with segment lengths (F, n - 1), file units.
"""
from __future__ import annotations

import numpy as np

IK_ITERATIONS = 32      # FABRIK passes at most (one pass = backward then forward)
IK_TOLERANCE = 1e-6     # x the chain's length: a frame is solved when its end is this close
EPS = 1e-12


def _norm(v: np.ndarray) -> np.ndarray:
    return np.linalg.norm(v, axis=-1)


def _toward(a: np.ndarray, b: np.ndarray, length: np.ndarray) -> np.ndarray:
    """The point at `length` from `a` on the way to `b`: a + (b - a) length / |b - a|; (F, 3)."""
    d = b - a
    return a + d * (length / np.maximum(_norm(d), EPS))[:, None]


def fabrik(Q: np.ndarray, lengths: np.ndarray, target: np.ndarray) -> np.ndarray:
    """FABRIK (Aristidou & Lasenby 2011) from the pose Q (F, n, 3) toward target (F, 3), the top
    kept. A target farther than the chain's length gets the straight chain pointing at it (as
    close as it reaches). Each frame stops once its end is within IK_TOLERANCE x the chain's
    length of the target, or after IK_ITERATIONS passes. Returns (F, n, 3)."""
    Q = np.array(Q, dtype=np.float64)
    F, n, _ = Q.shape
    L = np.asarray(lengths, dtype=np.float64)
    total = L.sum(axis=1)
    tol = IK_TOLERANCE * total
    top = Q[:, 0].copy()
    far = _norm(target - top) >= total
    if far.any():
        d = target[far] - top[far]
        d = d / np.maximum(_norm(d), EPS)[:, None]
        reach = np.concatenate([np.zeros((far.sum(), 1)), np.cumsum(L[far], axis=1)], axis=1)
        Q[far] = top[far][:, None] + reach[..., None] * d[:, None]
    active = ~far
    for _ in range(IK_ITERATIONS):
        active &= _norm(Q[:, -1] - target) > tol
        if not active.any():
            break
        P = Q[active]
        La = L[active]
        P[:, -1] = target[active]
        for k in range(n - 2, -1, -1):
            P[:, k] = _toward(P[:, k + 1], P[:, k], La[:, k])
        P[:, 0] = top[active]
        for k in range(n - 1):
            P[:, k + 1] = _toward(P[:, k], P[:, k + 1], La[:, k])
        Q[active] = P
    return Q


def rotate_about(v: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: vectors v (F, m, 3) turned by angle (F,) radians about unit axis (F, 3)."""
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    a = axis[:, None, :]
    return v * c + np.cross(a, v) * s + a * np.sum(a * v, axis=-1, keepdims=True) * (1.0 - c)


def keep_bend(Q: np.ndarray, bend: np.ndarray) -> np.ndarray:
    """The solved chain Q (F, n, 3) twisted about the line from its top to its end (which keeps
    every segment's length) so that its bend, the sum of its inner joints' offsets from the top
    across that line, points the way of `bend` (F, 3), e.g. the pose's before the solve; frames
    where either bend is shorter than 1e-6 x the chain's reach are left as they are."""
    Q = np.array(Q, dtype=np.float64)
    if Q.shape[1] < 3:
        return Q
    top = Q[:, 0]
    u = Q[:, -1] - top
    reach = _norm(u)
    u = u / np.maximum(reach, EPS)[:, None]
    rel = Q[:, 1:-1] - top[:, None]
    b = rel.sum(axis=1)

    def across(v):
        return v - np.sum(v * u, axis=-1, keepdims=True) * u

    b, r = across(b), across(np.asarray(bend, dtype=np.float64))
    nb, nr = _norm(b), _norm(r)
    ok = (nb > 1e-6 * reach) & (nr > 1e-6 * reach) & (reach > EPS)
    if not ok.any():
        return Q
    bh, rh = b[ok] / nb[ok, None], r[ok] / nr[ok, None]
    angle = np.arctan2(np.sum(u[ok] * np.cross(bh, rh), axis=-1), np.sum(bh * rh, axis=-1))
    Q[ok, 1:-1] = top[ok][:, None] + rotate_about(rel[ok], u[ok], angle)
    return Q


def swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(F, 3, 3) the shortest rotation turning the direction of a (F, 3) onto that of b; the
    identity where either is shorter than EPS; a half turn about an axis across a where they are
    opposite (within 1e-9)."""
    na, nb = _norm(a), _norm(b)
    ok = (na > EPS) & (nb > EPS)
    ah = a / np.maximum(na, EPS)[:, None]
    bh = b / np.maximum(nb, EPS)[:, None]
    v = np.cross(ah, bh)
    c = np.sum(ah * bh, axis=-1)
    F = a.shape[0]
    K = np.zeros((F, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    opposite = c < -1.0 + 1e-9
    R = np.eye(3) + K + (K @ K) / np.maximum(1.0 + c, 1e-9)[:, None, None]
    if np.any(opposite & ok):
        idx = np.flatnonzero(opposite & ok)
        e = np.eye(3)[np.argmin(np.abs(ah[idx]), axis=-1)]
        axis = np.cross(ah[idx], e)
        axis /= _norm(axis)[:, None]
        R[idx] = 2.0 * axis[:, :, None] * axis[:, None, :] - np.eye(3)
    R[~ok] = np.eye(3)
    return R


def chain_rotations(parent_glob: np.ndarray, local: np.ndarray, child_trans: np.ndarray, end_glob: np.ndarray,
                    Q: np.ndarray) -> np.ndarray:
    """New local rotations (F, n, 3, 3) of a chain's joints that put them at the solved positions Q
    (F, n, 3), each joint swung from its pose's segment direction onto the solved one (its twist
    kept), and the last joint's set so that its global rotation stays end_glob (F, 3, 3).

    parent_glob: (F, 3, 3) global rotation of the top's parent (identity for the root's child
    frame); local: (F, n, 3, 3) the chain's local rotations; child_trans: (F, n - 1, 3) the local
    translation of each joint's child on the chain."""
    F, n = Q.shape[:2]
    out = np.array(local, dtype=np.float64)
    G = parent_glob
    for k in range(n - 1):
        Gk = G @ local[:, k]
        old = np.einsum("fab,fb->fa", Gk, child_trans[:, k])
        Gk = swing(old, Q[:, k + 1] - Q[:, k]) @ Gk
        out[:, k] = np.swapaxes(G, -1, -2) @ Gk
        G = Gk
    out[:, n - 1] = np.swapaxes(G, -1, -2) @ end_glob
    return out

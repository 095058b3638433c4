"""The measures of docs/editing.md (trainer/evaluation/editing_eval.py): fidelity of kept frames and
joints in FK positions, the frame-to-frame change at joins, jitter of the generated frames and the
distance of the root from a path. Every position is in rest sizes (Skeleton.rest_size()).
"""
from __future__ import annotations

import numpy as np

from ..motion.features import heading_angle, up_rotation
from ..motion.metrics import heading_free_poses, mean_jitter, rest_size_positions
from ..motion.motion import Motion


def track(motion: Motion, heading_axis, up: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (F, K, 3) joints then End Sites in rest sizes, global rotations (F, J, 3, 3),
    heading (F,) radians about the up axis `up`, from the root's `heading_axis`) of a motion."""
    pos, glob = rest_size_positions(motion)
    return pos, glob, heading_angle(glob[:, 0], np.asarray(heading_axis, dtype=np.float64), up)


def _ground_path(pos: np.ndarray, theta: np.ndarray, up: int) -> np.ndarray:
    """The root's path from the first frame, turned so that the first frame faces forward0 (F, 3)."""
    d = pos[:, 0] - pos[0, 0]
    return d @ up_rotation(up, -theta[0]).T


def piece_fidelity(out: tuple, src: tuple, a: int, o: int, n: int, up: int) -> tuple[float, float]:
    """Largest error of a kept piece, source frames a..a+n-1 at output frames o..o+n-1: (pose about
    the root without heading, root path after aligning the piece's first frame's ground position
    and heading with the source's); out, src: (positions (F, K, 3), heading (F,)) in rest sizes."""
    (p, th), (q, ts) = out, src
    pose = np.abs(heading_free_poses(p[o:o + n], th[o:o + n], up) - heading_free_poses(q[a:a + n], ts[a:a + n], up)).max()
    path = np.abs(_ground_path(p[o:o + n], th[o:o + n], up) - _ground_path(q[a:a + n], ts[a:a + n], up)).max()
    return float(pose), float(path)


def part_fidelity(out_pos: np.ndarray, out_glob: np.ndarray, src_pos: np.ndarray, src_glob: np.ndarray,
                  points: list[int], top: int, parent: int) -> float:
    """Largest error of a kept body part over all frames: the part's points (joints and End Sites
    of the subtree) about its top joint, in the top joint's parent's frame, (F, K, 3) positions and
    (F, J, 3, 3) global rotations."""
    def local(pos, glob):
        rel = pos[:, points] - pos[:, top:top + 1]
        return np.einsum("fba,fkb->fka", glob[:, parent], rel)  # R^T rel
    return float(np.abs(local(out_pos, out_glob) - local(src_pos, src_glob)).max())


def frame_change(pos: np.ndarray) -> np.ndarray:
    """(F - 1,) mean over points of |p_{t+1} - p_t|: the frame-to-frame change of joint positions."""
    return np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean(axis=1)


def join_pairs(fixed: np.ndarray) -> list[int]:
    """Frames t where frame t and t + 1 differ in being fixed (fixed: (L,) bool, whole frames)."""
    return [int(t) for t in np.flatnonzero(fixed[1:] != fixed[:-1])]


def next_steps(fixed: np.ndarray) -> list[int]:
    """For each join of join_pairs(fixed), the next step on its generated side: frame t + 1 to t + 2
    after a kept run ends at t, t - 1 to t before one starts at t + 1 (its index t + 1, t - 1 in
    frame_change), where both frames of that step are generated; joins without one are left out."""
    L, out = fixed.shape[0], []
    for t in join_pairs(fixed):
        s = t + 1 if fixed[t] else t - 1
        if 0 <= s and s + 1 < L and not fixed[s] and not fixed[s + 1]:
            out.append(s)
    return out


def jitter_ratio_of(parts: list[tuple[float, int]], clip_pos: np.ndarray) -> float:
    """Mean acceleration of the pooled (sum, count) parts over the clip's mean acceleration."""
    s_in, n_in = mean_jitter(clip_pos)
    s, n = sum(p[0] for p in parts), sum(p[1] for p in parts)
    return float((s / max(n, 1)) / (s_in / max(n_in, 1)))


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each ground point (n, 2) to the polyline (K, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(((points[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - near, axis=-1).min(axis=1)

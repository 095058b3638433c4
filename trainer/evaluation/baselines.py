"""Baselines that need no model, to read the metrics against (trainer.motion.metrics).

- copy_baseline: the input itself, n times. Coverage 1, diversity 0: the upper bound of
  reproduction and the lower bound of novelty.
- recut_baseline: the input cut into random 1-3 second segments pasted end to end, the root
  trajectory continued across every cut, so that a model must beat a fair "motion graph without
  blending" to be worth its training.
"""
from __future__ import annotations

import copy

import numpy as np

from ..errors import UserError
from ..motion.features import detect_up_axis, heading_angle, up_rotation
from ..motion.metrics import root_heading_axis
from ..motion import rotations as rot
from ..motion.motion import Motion, local_transforms


def copy_baseline(motion: Motion, n: int) -> list[Motion]:
    """n independent copies of the motion."""
    return [copy.deepcopy(motion) for _ in range(n)]


def move_on_ground(trans: np.ndarray, rots: np.ndarray, up_axis: int, yaw: float, pivot: np.ndarray,
                   target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn the root about the up axis by `yaw` radians around the point `pivot` and then move
    `pivot` to `target`, on the ground plane only (heights are kept).

    trans: (F, J, 3) and rots: (F, J, 3, 3) local transforms (only joint 0 changes); pivot and
    target (3,) whose up components are ignored. Returns new arrays."""
    trans, rots = trans.copy(), rots.copy()
    R = up_rotation(up_axis, np.float64(yaw))
    p = trans[:, 0] - pivot
    p[:, up_axis] = 0.0
    p = p @ R.T + target
    p[:, up_axis] = trans[:, 0, up_axis]
    trans[:, 0] = p
    rots[:, 0] = R @ rots[:, 0]
    return trans, rots


def recut_baseline(motion: Motion, n: int, seconds_range: tuple[float, float] = (1.0, 3.0), seed: int = 0,
                   frames: int | None = None, up_axis: int | None = None) -> list[Motion]:
    """n random re-cuts of the input, each `frames` frames long (default: the input's length).

    Each motion is built from segments of uniformly random duration in `seconds_range` (the last
    one shorter where needed) taken from random places in the input. Every segment after the
    first is moved on the ground plane so that the input frame just before it (its start is
    drawn from frame 1 on) coincides, in root position and heading, with the last frame written
    so far: across a cut the root keeps the input's own step and turn, as in the input.
    """
    F = motion.num_frames
    total = F if frames is None else int(frames)
    lo, hi = (int(round(s * motion.fps)) for s in seconds_range)
    lo = max(lo, 1)
    hi = min(max(hi, lo), F - 1)
    if F < 2 or lo > hi:
        raise UserError(f"recut baseline: a {F}-frame clip at {motion.fps:.4g} fps is too short for "
                        f"{seconds_range[0]}-{seconds_range[1]} second segments")
    up = detect_up_axis(motion) if up_axis is None else up_axis
    axis = root_heading_axis(motion, up)
    trans, rots = local_transforms(motion)
    theta = heading_angle(rots[:, 0], axis, up)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        rows, root_t, root_r = [], [], []
        written = 0
        while written < total:
            length = min(int(rng.integers(lo, hi + 1)), total - written)
            if written == 0:
                start = int(rng.integers(0, F - length + 1))
                t, r = trans[start:start + length], rots[start:start + length]
            else:
                start = int(rng.integers(1, F - length + 1))
                last_p = root_t[-1][-1]
                last_yaw = heading_angle(root_r[-1][-1], axis, up)
                t, r = move_on_ground(trans[start:start + length], rots[start:start + length], up,
                                      float(last_yaw - theta[start - 1]), trans[start - 1, 0], last_p)
            rows.append(motion.data[start:start + length])
            root_t.append(t[:, 0])
            root_r.append(r[:, 0])
            written += length
        out.append(_with_root(motion, np.concatenate(rows), np.concatenate(root_t), np.concatenate(root_r)))
    return out


def _with_root(motion: Motion, data: np.ndarray, root_trans: np.ndarray, root_rots: np.ndarray) -> Motion:
    """A copy of `data` (F, C) with the root's channels rewritten from its translation (F, 3)
    and rotation (F, 3, 3); every other joint keeps its channel values exactly."""
    skel = motion.skeleton
    data = data.copy()
    chans, start = skel.channels[0], skel.channel_offsets()[0]
    order = skel.rotation_order(0)
    eul = rot.matrix_to_euler_continuous(root_rots, order) if order else None
    r = 0
    for k, c in enumerate(chans):
        if c.endswith("position"):
            data[:, start + k] = root_trans[:, "XYZ".index(c[0])]
        else:
            data[:, start + k] = eul[:, r]
            r += 1
    return Motion(skeleton=skel, data=data, frame_time=motion.frame_time)

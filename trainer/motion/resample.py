"""Resample a motion to another frame rate: slerp for rotations, linear for positions.

The clip keeps its duration: a clip of F frames at frame time ft spans D = (F - 1) * ft seconds
(first to last frame); the result has N = round(D * fps) + 1 frames at times k / fps, k = 0..N-1,
so it spans (N - 1) / fps, within half an output frame of D. A time past the last input frame (at
most half an output frame) holds the last input pose: nothing is extrapolated. Frame 0 is the
input's frame 0 pose; when D * fps is a whole number the last frame is the input's last pose.

Rotations: each joint's local rotation as a quaternion, made sign-continuous over time, slerped
between the two input frames around each output time. Positions (every position channel):
a + u * (b - a), so a channel that is constant stays exactly constant. The Euler angles of the
result are re-derived continuous in time (trainer.motion.motion.from_local_transforms).
"""
from __future__ import annotations

import math

import numpy as np

from . import rotations as rot
from .motion import Motion, from_local_transforms, local_transforms

MAX_FRAMES = 10_000_000  # an output longer than this is a mistake (e.g. --fps 1e9), not a motion


def resample_times(num_frames: int, frame_time: float, fps: float) -> np.ndarray:
    """Output times in input frames (N,) float64: k / fps / frame_time, clipped to the last frame.
    Times within 1e-9 frames of a whole frame are that frame (120 -> 30 fps picks every 4th
    frame exactly, although 1/120 s has no exact binary value)."""
    duration = (num_frames - 1) * frame_time
    n = int(round(duration * fps)) + 1
    src = np.arange(n) / (fps * frame_time)
    whole = np.round(src)
    src = np.where(np.abs(src - whole) < 1e-9, whole, src)
    return np.minimum(src, num_frames - 1.0)


def resample(motion: Motion, fps: float) -> Motion:
    """The motion at `fps` frames per second (frame_time = 1 / fps), same skeleton, same duration
    (see the module docstring). ValueError for an fps that is not a positive finite number."""
    try:
        fps = float(fps)
    except (TypeError, ValueError):
        raise ValueError(f"fps must be a positive number, got {fps!r}") from None
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    skel = motion.skeleton
    F = motion.num_frames
    n = round((F - 1) * motion.frame_time * fps) + 1
    if n > MAX_FRAMES:
        raise ValueError(f"resampling to {fps:g} fps would make {n} frames; at most {MAX_FRAMES} are allowed")
    src = resample_times(F, motion.frame_time, fps)
    i0 = np.minimum(np.floor(src).astype(np.int64), max(F - 2, 0))
    i1 = np.minimum(i0 + 1, F - 1)
    u = src - i0  # (N,) in [0, 1]
    trans, rots = local_transforms(motion)
    new_trans = trans[i0] + u[:, None, None] * (trans[i1] - trans[i0])
    q = rot.quat_continuous(rot.matrix_to_quat(rots))  # (F, J, 4)
    qs = rot.quat_slerp(q[i0], q[i1], np.broadcast_to(u[:, None], (len(u), skel.num_joints)))
    new_rots = rot.quat_to_matrix(qs)
    # Frames that land exactly on an input frame keep its rotation exactly (no quaternion round trip).
    exact = u == 0.0
    new_rots[exact] = rots[i0[exact]]
    exact1 = u == 1.0
    new_rots[exact1] = rots[i1[exact1]]
    return from_local_transforms(skel, new_trans, new_rots, 1.0 / fps)

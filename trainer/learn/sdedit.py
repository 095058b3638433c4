"""Variety (SDEdit, shared/DIFFUSION.md "SDEdit start"): instead of pure noise, start sampling from
the training clip noised to step t0 and denoise from there. The same rules as web/src/core/sdedit.ts.

variety 1 is "fully new" (the usual start from x_T: no clip involved); variety 0 is "as close to
the clip as the model goes" (t0 = 1% of T: little noise, so the result stays near the clip). In
between t0 rises linearly with the variety. The crowd page's "closeness to the original" is
1 - variety.

The clip (manifest clip.f32: normalized (C, clip_frames) float32) is cut to the sample's length
from an offset drawn from the sample's seed, wrapping around to its start when the sample is longer.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import UserError
from .rng import mix32, sample_seed, uniform

OFFSET_SALT = 0x5BD1E995  # separates the clip offset's draw from the sample's noise


def variety_step(variety: float, T: int) -> int | None:
    """The SDEdit start step t0 for a variety in [0, 1], or None for variety 1 (pure noise)."""
    if not (0.0 <= variety <= 1.0):
        raise UserError(f"variety is {variety}, expected a number from 0 to 1")
    if variety == 1.0:
        return None
    t_min = max(1, round_half_up(0.01 * T))
    return round_half_up(t_min + (T - 1 - t_min) * variety)


def round_half_up(v: float) -> int:
    """JavaScript's Math.round for the values used here (x.5 goes up)."""
    return int(math.floor(v + 0.5))


def clip_offset(seed_b: int, clip_frames: int) -> int:
    """Where sample seed seed_b's clip window starts: a frame 0 .. clip_frames - 1."""
    return int(uniform(int(mix32((seed_b ^ OFFSET_SALT) & 0xFFFFFFFF)), 0) * clip_frames)


def clip_window(z: np.ndarray, frames: int, offset: int) -> np.ndarray:
    """Frames offset .. offset + frames - 1 of the clip z (C, clip_frames), wrapping past its end: (C, frames)."""
    return z[:, (offset + np.arange(frames)) % z.shape[1]]


def start_windows(clip: np.ndarray, seed: int, n: int, frames: int) -> np.ndarray:
    """The clip windows of samples 0..n-1 of user seed `seed`: (n, C, frames), each from its own offset."""
    return np.stack([clip_window(clip, frames, clip_offset(sample_seed(seed, b), clip.shape[1])) for b in range(n)])

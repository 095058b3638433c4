"""Where the training crops start: weights that show every frame of the clip about equally often.

With crop starts drawn uniformly from 0..F-L, a frame in the middle of the clip is inside L of
the F-L+1 possible crops but the first and the last frame are inside one each: on the crab (384
frames, crops of 127) the clip's ends were seen 1/80 as often as its middle, and the samples
then missed the clip's last seconds (coverage of its last 100 frames 0.2, of the rest 0.9).
even_start_weights reweights the starts so that frame coverage is nearly flat (the ends at
0.7-0.9 of the mean): a multiplicative fixed-point iteration of p_s <- p_s * mean over the
crop's frames of (1 / coverage), which lowers starts whose frames are seen too often.
"""
from __future__ import annotations

import numpy as np


def frame_coverage(p: np.ndarray, L: int) -> np.ndarray:
    """(F,) probability that each frame is inside a crop of L frames whose start has weights p (S,), F = S + L - 1."""
    return np.convolve(p, np.ones(L))


def even_start_weights(F: int, L: int, iterations: int = 500) -> np.ndarray:
    """(F - L + 1,) start probabilities (sum 1) for crops of L frames of an F-frame clip."""
    S = F - L + 1
    if S < 1:
        raise ValueError(f"crops of {L} frames do not fit a clip of {F}")
    p = np.full(S, 1.0 / S)
    for _ in range(iterations):
        inv = np.concatenate([[0.0], np.cumsum(1.0 / frame_coverage(p, L))])
        p *= (inv[L:] - inv[:-L]) / L  # mean of 1 / coverage over each crop's frames
        p /= p.sum()
    return p

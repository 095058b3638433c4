"""Where the training crops start: weights that show every frame of the clip about equally often.

With crop starts drawn uniformly from 0..F-L, a frame in the middle of the clip is inside L of
the F-L+1 possible crops but the first and the last frame are inside one each, so a model sees
the clip's ends far less often than its middle, and its samples then miss them (measured on the
crab: docs/quality.md, section 3). even_start_weights reweights the starts so that frame
coverage is nearly flat: a multiplicative fixed-point iteration of p_s <- p_s * mean over the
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


def segment_start_weights(lengths: list[int], L: int, even: bool = True) -> np.ndarray:
    """Start probabilities (sum 1) over the frames of several clips laid end to end (lengths,
    frames each), for crops of L frames that never cross from one clip into the next: 0 for a
    start whose crop would, and for every start of a clip shorter than L. Each clip gets a share
    proportional to its frames; inside it the starts are even_start_weights (even) or uniform.
    The one-clip case is even_start_weights(F, L) (or uniform) followed by L - 1 zeros."""
    parts, total = [], sum(n for n in lengths if n >= L)
    if total == 0:
        raise ValueError(f"crops of {L} frames do not fit any of clips of {lengths} frames")
    for n in lengths:
        w = np.zeros(n)
        if n >= L:
            p = even_start_weights(n, L) if even else np.full(n - L + 1, 1.0 / (n - L + 1))
            w[: n - L + 1] = p * n / total
        parts.append(w)
    return np.concatenate(parts)

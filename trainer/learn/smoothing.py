"""Temporal smoothing of sampled features, the last step of sampling in both languages.

The denoiser's final x0 carries frame-to-frame noise that the clip does not have (a jitter
ratio of 1.3-2 on the clips of docs/quality.md). A small Gaussian over time removes it and
leaves the motion itself alone: sigma = 1 frame took the jitter ratio from 1.32 to 0.95 on the
crab with coverage and global diversity unchanged (docs/quality.md).

smooth_time(z, sigma, circular) is defined exactly so that web/src/core/smoothing.ts computes the
same numbers: weights w[i] = exp(-i^2 / (2 sigma^2)) for |i| <= r = ceil(3 sigma), divided by
their sum; frames past the ends repeat the end frame ("edge"), or wrap around for a seamless
loop (circular). sigma = 0 returns z unchanged.

smoothing_for(sampling, variety) is the sigma a sampling run at that variety uses: a model
calibrated per variety (trainer.learn.calibrate_variety) has manifest sampling.smoothing_by_variety,
[[variety, sigma], ...] by rising variety, read piecewise linearly in the variety and held at its
ends; without it, sampling.smoothing at every variety. web/src/core/smoothing.ts has the same rule.
"""
from __future__ import annotations

import math

import numpy as np

DEFAULT_SMOOTHING = 1.0  # sigma in frames that train writes into manifest.sampling.smoothing


def smoothing_for(sampling: dict, variety: float = 1.0) -> float:
    """Sigma in frames for sampling at `variety` (0..1) with a manifest's `sampling` object."""
    table = sampling.get("smoothing_by_variety")
    if not table:
        return float(sampling.get("smoothing", 0.0))
    if variety <= table[0][0]:
        return float(table[0][1])
    for (v0, s0), (v1, s1) in zip(table, table[1:]):
        if variety <= v1:
            return float(s0 + (s1 - s0) * (variety - v0) / (v1 - v0))
    return float(table[-1][1])


def gaussian_weights(sigma: float) -> np.ndarray:
    """(2r + 1,) normalized weights, r = ceil(3 sigma) frames."""
    r = int(math.ceil(3.0 * sigma))
    i = np.arange(-r, r + 1, dtype=np.float64)
    w = np.exp(-(i * i) / (2.0 * sigma * sigma))
    return w / w.sum()


def smooth_time(z: np.ndarray, sigma: float, circular: bool = False) -> np.ndarray:
    """(..., L) -> (..., L): Gaussian smoothing along the last (time) axis; sigma in frames."""
    if sigma <= 0:
        return z
    w = gaussian_weights(sigma)
    r = (len(w) - 1) // 2
    L = z.shape[-1]
    idx = np.arange(-r, L + r)
    idx = np.mod(idx, L) if circular else np.clip(idx, 0, L - 1)
    padded = z[..., idx]
    out = np.zeros(z.shape, dtype=np.float64)
    for k, wk in enumerate(w):
        out += wk * padded[..., k:k + L]
    return out

"""Seeded Gaussian noise, identical in Python and TypeScript (shared/DIFFUSION.md, "Seeded noise").

Counter based: value n of a stream depends only on (seed, n), so any slice is computed directly
and sample b of seed S is the same whatever else is generated with it. All arithmetic is 32-bit
unsigned (done in uint64 and masked), vectorised over n.
"""
from __future__ import annotations

import numpy as np

M32 = np.uint64(0xFFFFFFFF)
GOLDEN = 0x6D2B79F5   # mulberry32's increment
SAMPLE_MIX = 0x9E3779B9  # 2^32 / golden ratio, separates the samples of one seed


def _imul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Low 32 bits of a * b for uint32 values held in uint64 (JavaScript's Math.imul, unsigned)."""
    return (a * b) & M32


def mix32(a) -> np.ndarray:
    """One mulberry32 step from state a: uint32 array (or int) -> uint64 array of uint32 values."""
    a = (np.asarray(a, dtype=np.uint64) + np.uint64(GOLDEN)) & M32
    t = _imul(a ^ (a >> np.uint64(15)), a | np.uint64(1))
    t = ((t + _imul(t ^ (t >> np.uint64(7)), t | np.uint64(61))) & M32) ^ t
    return (t ^ (t >> np.uint64(14))) & M32


def uniform(seed: int, n) -> np.ndarray:
    """uniform(seed, n) in [0, 1), float64, for integer counters n (array)."""
    n = np.asarray(n, dtype=np.uint64) & M32
    state = (np.uint64(seed & 0xFFFFFFFF) + _imul(n, np.uint64(GOLDEN))) & M32
    return mix32(state).astype(np.float64) / 4294967296.0


def gaussian(seed: int, start: int, count: int) -> np.ndarray:
    """gaussian(seed, n) for n = start .. start + count - 1, float64 (count,): Box-Muller on the
    pair m = n // 2 (n even: r cos(2 pi u2), odd: r sin(2 pi u2))."""
    n = np.arange(start, start + count, dtype=np.uint64)
    m = n >> np.uint64(1)
    u1 = uniform(seed, m * np.uint64(2))
    u2 = uniform(seed, m * np.uint64(2) + np.uint64(1))
    r = np.sqrt(-2.0 * np.log(1.0 - u1))
    ang = 2.0 * np.pi * u2
    return np.where((n & np.uint64(1)) == 0, r * np.cos(ang), r * np.sin(ang))


def sample_seed(seed: int, b: int) -> int:
    """The stream seed of sample b of a batch generated with user seed `seed`."""
    return int(mix32((seed + b * SAMPLE_MIX) & 0xFFFFFFFF))


def noise(seed_b: int, k: int, channels: int, frames: int) -> np.ndarray:
    """Draw k of one sample (k = 0: x_T; k >= 1: the noise of the k-th step taken), (C, L)
    float64: element (c, i) is gaussian(seed_b, k * C * L + c * L + i)."""
    size = channels * frames
    return gaussian(seed_b, k * size, size).reshape(channels, frames)


def batch_noise(seed: int, k: int, batch: int, channels: int, frames: int) -> np.ndarray:
    """Draw k of samples 0..batch-1 of user seed `seed`, (B, C, L) float64."""
    return np.stack([noise(sample_seed(seed, b), k, channels, frames) for b in range(batch)])

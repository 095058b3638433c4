"""Seamless joins of an inpainted motion by inertialization (offset blending; Bollo, "Inertialization:
High-Performance Animation Transitions in Gears of War", GDC 2018), shared/DIFFUSION.md
"Conditioning by inpainting", "Joins". The same names as web/src/core/joins.ts.

The sampler returns the fixed values exactly, but the network's generated frames next to them do
not continue them: the step between a kept and a generated frame is larger than the clip's own.
After output smoothing and restore_fixed, and before decoding, each join gets an offset on its
GENERATED side only, per channel, in normalized feature space; fixed values are never changed:

- A run of frames fixed on channel c ends at frame k and frame k + 1 is generated: the kept run
  would continue at `target = z[k] + v` with `v = z[k] - z[k - 1]` (the run's own last step; for a
  one-frame run, a keyframe, `v = (z[k + 1] - z[k - 1]) / 2` from its generated neighbours, or the
  one neighbour's step at the motion's ends). Generated frames k + j, j = 1, 2, ... get
  `d * ease((j - 1) / W)` with `d = target - z[k + 1]`, so frame k + 1 lands on the target and the
  offset fades out.
- Mirrored for a generated run that enters a kept run at frame s: `target = z[s] - v`,
  `v = z[s + 1] - z[s]`, offsets on frames s - j.
- `ease(u) = 1 - (10 u^3 - 15 u^4 + 6 u^5)` for 0 <= u <= 1 (one minus the quintic smootherstep,
  zero slope and curvature at both ends), 0 beyond: the offset is d on the join's first generated
  frame and 0 from j = W + 1 on.
- `W = width` (join_width: receptive_field - 1; the offset is then nonzero on frames j = 1 .. rf - 1,
  the generated frames whose receptive field reaches a frame whose receptive field holds the kept
  frame: two half-widths (rf - 1) / 2; docs/editing.md measures other widths) toward the motion's end; in a gap of n generated frames closed by fixed
  frames on both sides, `W = min(width, n - 1)`, so each join's offset is 0 on the other join's
  first frame and both land on their targets. Offsets of the two joins of one gap add. A gap of
  one frame gets none (W = 0).
- Not circular: a seamless loop's wrap is not blended (its smoothing is, loop.ts).
"""
from __future__ import annotations

import numpy as np

from .inpaint import restore_fixed


def join_width(manifest: dict) -> int:
    """Frames an offset takes to fade: receptive_field - 1 of the manifest's network (at least 1)."""
    return max(1, int(manifest["model"]["receptive_field"]) - 1)


def ease(u: np.ndarray) -> np.ndarray:
    """1 - smootherstep(u) on [0, 1], 0 beyond 1: 1 at u = 0, 0 at u = 1, zero slope at both ends."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return 1.0 - u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def _runs(on: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [s, e] (inclusive) of True in a (L,) bool row."""
    d = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return [(int(s), int(e)) for s, e in zip(starts, ends)]


def _single_step(x: np.ndarray, k: int) -> float:
    """The step through a one-frame run at k, from its generated neighbours."""
    L = x.shape[0]
    if 0 < k < L - 1:
        return 0.5 * (x[k + 1] - x[k - 1])
    if k == 0 and L >= 3:
        return float(x[2] - x[1])
    if k == L - 1 and L >= 3:
        return float(x[L - 2] - x[L - 3])
    return 0.0


def row_offsets(x: np.ndarray, on: np.ndarray, width: int) -> np.ndarray:
    """The offsets (L,) of one channel's values x (L,) with fixed frames on (L,) bool: 0 on fixed frames."""
    L = x.shape[0]
    off = np.zeros(L)
    runs = _runs(on)
    for i, (s, e) in enumerate(runs):
        if e + 1 < L:  # a kept run ends, generated frames follow up to the next run (or the end)
            nxt = runs[i + 1][0] if i + 1 < len(runs) else L
            n = nxt - e - 1
            W = width if nxt == L else min(width, n - 1)
            if W >= 1:
                v = x[e] - x[e - 1] if e > s else _single_step(x, e)
                d = x[e] + v - x[e + 1]
                j = np.arange(1, min(W, n) + 1)
                off[e + j] += d * ease((j - 1) / W)
        if s > 0:  # a generated run enters a kept run at s
            prv = runs[i - 1][1] if i > 0 else -1
            n = s - prv - 1
            W = width if prv == -1 else min(width, n - 1)
            if W >= 1:
                v = x[s + 1] - x[s] if e > s else _single_step(x, s)
                d = x[s] - v - x[s - 1]
                j = np.arange(1, min(W, n) + 1)
                off[s - j] += d * ease((j - 1) / W)
    return off


def blend_joins(z: np.ndarray, mask: np.ndarray, width: int) -> np.ndarray:
    """z (B, C, L) or (C, L) after smoothing and restore_fixed, with each join's offset added on its
    generated side; values where mask > 0.5 are z's own, bit for bit (a selection). width: join_width."""
    z = np.asarray(z, dtype=np.float64)
    on = np.asarray(mask) > 0.5
    if z.shape != on.shape:
        raise ValueError(f"blend_joins: z {z.shape} and mask {on.shape} must have one shape")
    if width < 1 or not on.any():
        return z
    flat_z, flat_on = z.reshape(-1, z.shape[-1]), on.reshape(-1, z.shape[-1])
    off = np.zeros_like(flat_z)
    for r in np.flatnonzero(flat_on.any(axis=1) & ~flat_on.all(axis=1)):
        off[r] = row_offsets(flat_z[r], flat_on[r], width)
    off = off.reshape(z.shape)
    return np.where(on | (off == 0.0), z, z + off)


def restore_and_blend(z: np.ndarray, inpaint, width: int) -> np.ndarray:
    """After output smoothing: the fixed values put back (restore_fixed), then the joins blended."""
    z = restore_fixed(z, inpaint)
    return z if inpaint is None else blend_joins(z, inpaint.mask, width)

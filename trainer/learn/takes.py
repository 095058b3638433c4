"""Best of several takes: every motion is drawn `takes` times and the take that shows most of the clip is kept.

From noise alone a model trained on one clip sometimes walks the clip's walk and sometimes drifts
off it: on normal.bvh single samples of one model cover anything from 0.00 to 1.00 of the clip
(docs/quality.md, section 9). Drawing each motion TAKES times and keeping the take whose own
coverage of the training clip is highest (trainer.motion.metrics.coverage, GANimator's: the share
of the clip's 1-s windows that the take reproduces within 0.05 rest sizes) keeps the takes that
are "more of this motion"; the variety calibration (trainer.learn.calibrate_variety) chooses the
default variety on the kept takes, so that the kept takes are as novel as they can be while they
still show the clip. Cost: TAKES times the network calls. Measured on every trainable clip of
the broad set against GenMM (docs/quality.md, "Best of three takes").

Take j of a motion drawn with seed S is that motion drawn with seed take_seed(S, j): its own
noise and its own SDEdit clip window (shared/DIFFUSION.md "Takes"); take 0 is seed S itself, so
one take is plain sampling. The kept take is the one with the highest coverage, the lowest j on
a tie. Motions shorter than the coverage's 1-s window cannot be scored and keep take 0; directed
generation (inpainting: kept pieces, joints, paths) draws one take, its fixed values already tie
it to its source. web/src/core/takes.ts is the same in the browser (golden vectors:
shared/vectors/takes.json).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..motion.metrics import at_metric_fps, coverage
from ..motion.motion import Motion
from .rng import M32, SAMPLE_MIX, mix32

TAKES = 3          # takes per motion: the first count tried (docs/quality.md), not tuned
TAKE_MIX = 0x85EBCA6B  # separates the takes' seeds from the samples' (rng.SAMPLE_MIX) and the crowd's batches
WINDOW = 30        # frames at METRIC_FPS: the coverage's window (trainer.motion.metrics.score's coverage_frames)


def take_seed(seed: int, j: int) -> int:
    """The seed take j of a motion drawn with `seed` is drawn with: seed itself for j = 0, else
    mix32(((seed XOR TAKE_MIX) + j * 0x9E3779B9) mod 2^32)."""
    if j == 0:
        return int(seed) & 0xFFFFFFFF
    return int(mix32((np.uint64((int(seed) & 0xFFFFFFFF) ^ TAKE_MIX) + np.uint64(j * SAMPLE_MIX)) & M32))


def takes_reference(model_dir, manifest: dict) -> Motion | None:
    """The training clip the takes are compared with, as the browser has it (web/src/pages/single/clip.ts):
    the folder's clip features (clip.f32) decoded at the clip's start, else its clip.bvh, else None."""
    from .footlock_samples import clip_reference
    from .sample import clip_features, to_motion

    z = clip_features(model_dir, manifest)
    return to_motion(manifest, z, manifest["start"]) if z is not None else clip_reference(model_dir, manifest)


def default_takes(manifest: dict) -> int:
    """The model's takes per motion: manifest sampling.takes (written by the variety calibration,
    which chose the variety on the kept takes), 1 when it has none."""
    return int(manifest.get("sampling", {}).get("takes", 1))


def takes_for(model_dir, manifest: dict, takes: int | None = None) -> tuple[int, Motion | None]:
    """(takes, the clip they are compared with): takes None = the manifest's (default_takes); the
    clip (takes_reference) is read only when there is more than one take."""
    takes = default_takes(manifest) if takes is None else int(takes)
    return takes, takes_reference(model_dir, manifest) if takes > 1 else None


def take_coverage(reference: Motion, motions: list[Motion], up_axis: int) -> np.ndarray:
    """(len(motions),) each motion's coverage of the reference clip (metrics.coverage); -1 for a
    motion (or a reference) shorter than the coverage's 1-s window at METRIC_FPS."""
    ref, at_fps = at_metric_fps(reference), [at_metric_fps(m) for m in motions]  # resampled once; coverage keeps them
    ok = [k for k, m in enumerate(at_fps) if m.num_frames >= WINDOW]
    out = np.full(len(motions), -1.0)
    if ok and ref.num_frames >= WINDOW:
        out[ok] = coverage(ref, [at_fps[k] for k in ok], up_axis)
    return out


def best_takes(cover: np.ndarray) -> np.ndarray:
    """The kept take of every motion, (n,) ints, from cover (takes, n): the highest coverage, the
    lowest take on a tie (take 0 when none could be scored)."""
    return np.argmax(np.asarray(cover), axis=0)


def draw_best(draw: Callable[[int], list[Motion]], seed: int, takes: int, reference: Motion | None,
              up_axis: int) -> tuple[list[Motion], str]:
    """The motions draw(seed) makes, each replaced by the best of its `takes` takes
    (draw(take_seed(seed, j)) for j < takes), and one line for the user saying what was kept.
    One take, or no reference clip: draw(seed) as it is (the line says why when takes were asked)."""
    if takes <= 1:
        return draw(seed), ""
    if reference is None:
        return draw(seed), "one take per motion: the model folder has no training clip (clip.bvh) to compare takes with"
    drawn = [draw(take_seed(seed, j)) for j in range(takes)]
    n = len(drawn[0])
    cover = take_coverage(reference, [m for d in drawn for m in d], up_axis).reshape(takes, n)  # the clip prepared once
    if (cover < 0).all():
        return drawn[0], "one take per motion: the motions are shorter than the 1-s window that takes are compared on"
    keep = best_takes(cover)
    kept = cover[keep, np.arange(n)]
    line = (f"kept the best of {takes} takes of each motion: they show {kept[kept >= 0].mean():.0%} of the clip's 1-s "
            f"windows on average (all takes {cover[cover >= 0].mean():.0%}; --takes 1 keeps every first take)")
    return [drawn[keep[b]][b] for b in range(n)], line

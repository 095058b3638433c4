"""Best of several takes: every motion is drawn `takes` times, and of the takes that show nearly as
much of the clip as its best one, the most novel is kept.

From noise alone a model trained on one clip sometimes walks the clip's walk and sometimes drifts
off it: on normal.bvh single samples of one model cover anything from 0.00 to 1.00 of the clip
(docs/quality.md, section 9). Each motion is drawn TAKES times and every take is measured against
the training clip: its coverage (trainer.motion.metrics.coverage, GANimator's: the share of the
clip's 1-s windows that the take reproduces within 0.05 rest sizes) and, for the contenders (the
takes whose coverage is at least NEAR times the motion's best take's), its novelty (GANimator's
global diversity, trainer.motion.metrics.global_diversity: the patched nearest neighbour cost per
frame against the clip). The kept take is the contender with the highest novelty: "more of this
motion" first, and among the takes that are, the one that replays the clip least. The variety
calibration (trainer.learn.calibrate_variety) chooses the default variety on the kept takes.
Cost: TAKES times the network calls. Measured on every trainable clip of the broad set against
GenMM (docs/quality.md, "Best of three takes").

Take j of a motion drawn with seed S is that motion drawn with seed take_seed(S, j): its own
noise and its own SDEdit clip window (shared/DIFFUSION.md "Takes"); take 0 is seed S itself, so
one take is plain sampling. Ties go to the lowest j. Motions shorter than the metrics' 1-s window
cannot be scored and keep take 0; directed
generation (inpainting: kept pieces, joints, paths) draws one take, its fixed values already tie
it to its source. web/src/core/takes.ts is the same in the browser (golden vectors:
shared/vectors/takes.json).
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from ..motion.metrics import METRIC_FPS, Track, at_metric_fps, tracks, tracks_coverage, tracks_global_diversity
from ..motion.motion import Motion
from .rng import M32, SAMPLE_MIX, mix32

TAKES = 3          # takes per motion: the first count tried (docs/quality.md), not tuned
TAKE_MIX = 0x85EBCA6B  # separates the takes' seeds from the samples' (rng.SAMPLE_MIX) and the crowd's batches
WINDOW = 30        # frames at METRIC_FPS: the coverage's window and the patches' shortest (metrics.score's
#                    coverage_frames and patch_frames)
NEAR = 0.85        # a contender's coverage is at least NEAR x its motion's best take's: the share the variety
#                    calibration keeps (calibrate_variety.KEEP), not tuned separately (docs/quality.md)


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


class PreparedTakes(NamedTuple):
    """Takes made ready for both measures once (resampled to METRIC_FPS, FK'd to rest-size positions
    with their headings): the reference's track and one track per motion, None for a motion the
    metrics cannot score (and for all of them when the reference is shorter than the 1-s window)."""
    reference: Track | None
    takes: list[Track | None]
    up: int


def prepare_takes(reference: Motion, motions: list[Motion], up_axis: int) -> PreparedTakes:
    """The reference clip and `motions` as take_coverage and take_novelty measure them (metrics.tracks)."""
    ref = at_metric_fps(reference)
    at_fps = [at_metric_fps(m) for m in motions]
    ok = [k for k, m in enumerate(at_fps) if m.num_frames >= WINDOW] if ref.num_frames >= WINDOW else []
    if not ok:
        return PreparedTakes(None, [None] * len(motions), int(up_axis))
    t_in, t_ok, up = tracks(ref, [at_fps[k] for k in ok], up_axis, METRIC_FPS, WINDOW)
    out: list[Track | None] = [None] * len(motions)
    for k, t in zip(ok, t_ok):
        out[k] = t
    return PreparedTakes(t_in, out, up)


def _measure(prepared: PreparedTakes, measure, which: np.ndarray | None = None) -> np.ndarray:
    """(len(takes),) measure(reference track, [take tracks], up) for the scorable takes (only those
    where `which` is True, when given), -1 for the others."""
    out = np.full(len(prepared.takes), -1.0)
    idx = [k for k, t in enumerate(prepared.takes) if t is not None and (which is None or which[k])]
    if idx:
        out[idx] = measure(prepared.reference, [prepared.takes[k] for k in idx], prepared.up, WINDOW)
    return out


def take_coverage(reference: Motion, motions: list[Motion], up_axis: int) -> np.ndarray:
    """(len(motions),) each motion's coverage of the reference clip (metrics.coverage); -1 for a
    motion (or a reference) shorter than the coverage's 1-s window at METRIC_FPS."""
    return _measure(prepare_takes(reference, motions, up_axis), tracks_coverage)


def take_novelty(reference: Motion, motions: list[Motion], up_axis: int) -> np.ndarray:
    """(len(motions),) each motion's global diversity against the reference clip
    (metrics.global_diversity, rest sizes); -1 for a motion (or a reference) shorter than the 1-s window."""
    return _measure(prepare_takes(reference, motions, up_axis), tracks_global_diversity)


def contenders(cover: np.ndarray, near: float = NEAR) -> np.ndarray:
    """(takes, n) bools from cover (takes, n): the takes whose coverage is at least `near` times
    their motion's best take's; none for a motion no take of which could be scored (all -1)."""
    cover = np.asarray(cover, dtype=np.float64)
    best = cover.max(axis=0, keepdims=True)
    return (cover >= near * best) & (cover >= 0) & (best >= 0)


def kept_takes(cover: np.ndarray, novelty: np.ndarray, near: float = NEAR) -> np.ndarray:
    """The kept take of every motion, (n,) ints, from cover and novelty (takes, n): among the
    contenders the highest novelty, the lowest take on a tie; take 0 when none could be scored.
    Only the contenders' novelty is read."""
    ok = contenders(cover, near)
    score = np.where(ok, np.asarray(novelty, dtype=np.float64), -np.inf)
    return np.where(ok.any(axis=0), np.argmax(score, axis=0), 0)


def judge_takes(reference: Motion, motions: list[Motion], takes: int, up_axis: int) -> tuple[np.ndarray, np.ndarray]:
    """(kept (n,), cover (takes, n)) for `motions`, take-major (takes * n): each motion's kept take
    (kept_takes) and every take's coverage; the novelty is measured on the contenders only."""
    n = len(motions) // takes
    prepared = prepare_takes(reference, motions, up_axis)  # resampled and FK'd once for both measures
    cover = _measure(prepared, tracks_coverage).reshape(takes, n)
    novelty = _measure(prepared, tracks_global_diversity, contenders(cover).ravel()).reshape(takes, n)
    return kept_takes(cover, novelty), cover


def draw_best(draw: Callable[[int], list[Motion]], seed: int, takes: int, reference: Motion | None,
              up_axis: int) -> tuple[list[Motion], str]:
    """The motions draw(seed) makes, each replaced by its kept take of `takes` (draw(take_seed(seed, j))
    for j < takes, judge_takes), and one line for the user saying what was kept.
    One take, or no reference clip: draw(seed) as it is (the line says why when takes were asked)."""
    if takes <= 1:
        return draw(seed), ""
    if reference is None:
        return draw(seed), "one take per motion: the model folder has no training clip (clip.bvh) to compare takes with"
    drawn = [draw(take_seed(seed, j)) for j in range(takes)]
    n = len(drawn[0])
    keep, cover = judge_takes(reference, [m for d in drawn for m in d], takes, up_axis)
    if (cover < 0).all():
        return drawn[0], "one take per motion: the motions are shorter than the 1-s window that takes are compared on"
    kept = cover[keep, np.arange(n)]
    line = (f"kept the most novel of {takes} takes of each motion among those that show nearly as much of the clip "
            f"as its best: they show {kept[kept >= 0].mean():.0%} of the clip's 1-s windows on average "
            f"(all takes {cover[cover >= 0].mean():.0%}; --takes 1 keeps every first take)")
    return [drawn[keep[b]][b] for b in range(n)], line

"""The default variety matched to the model: the value manifest.sampling.variety gets.

A model trained on one clip makes motions anywhere between "the clip played again" and "new
motion in the clip's style"; the variety (trainer/learn/sdedit.py: 1 = from pure noise, lower =
from the clip noised less) moves along that line at sampling time without retraining. Where the
default should sit differs from model to model (docs/quality.md, "On any clip": from pure noise,
one clip's samples each show all of it, another's a tenth of it).

For trainer.learn.calibrate, calibrate_variety samples SAMPLES motions at the clip's length the
way the app does (50 DDIM steps, the calibration's own seed so that the evaluation's seed-0
samples are not the ones it was fitted on) at every candidate in VARIETIES, smooths each
variety's samples with the smallest sigma that makes them as smooth as the clip
(trainer.learn.calibrate.smallest_sigma: a start from the clip noised less needs less), and
measures their coverage of the clip (per sample, then averaged: trainer.motion.metrics.coverage).
Every sample is drawn TAKES times and the take sampling keeps is the one measured (trainer/learn/
takes.py: of the takes that show nearly as much of the clip as the best one, the most novel;
manifest sampling.takes gets TAKES), so the variety is chosen for the motions the user is shown;
the smoothing is chosen on all takes together.
Every variety's sigma goes into manifest sampling.smoothing_by_variety, which sampling reads at
the variety it runs with (trainer.learn.smoothing.smoothing_for). It keeps the highest variety
(the most novel) whose coverage is at least KEEP times the best coverage any candidate reached:
the most novel setting that still shows nearly as much of the clip as this model can show. Coverage rises and novelty
falls as the variety goes down, so the rule stops where the rise has flattened out.

Feet: the motions the user gets have their feet locked (trainer.motion.footlock, on by default), and
the lock holds a planted foot only as far as its leash: where the generated feet drift under the
body the locked feet still slide (docs/footlock.md). Each variety's kept takes are locked against
the clip and their skate ratio measured (trainer.motion.metrics.skate_ratio: the planted feet's
speed over the clip's; issue 17's bar FEET). Of the varieties the coverage rule keeps, the highest
whose locked feet are within FEET is the default; where none of them is (or the skeleton has no
feet the lock finds), the coverage rule alone decides, as before. On normal.bvh the most novel
kept varieties walk with their feet dragged along (locked skate 1.8 at 0.97-0.98, 1.03 at 0.95:
docs/quality.md, "Feet in the variety calibration").

Nothing here looks at another method's outputs: the rule uses the model and its own clip only.
KEEP and the candidates were chosen on the broad evaluation set (docs/quality.md says how, and
how many clips each KEEP would pass).
"""
from __future__ import annotations

import numpy as np

from ..motion.motion import Motion
from .calibrate import TARGET_JITTER, smallest_sigma, smoothing_record
from .diffusion import respaced_timesteps
from .sdedit import variety_step
from .takes import TAKES, judge_takes, take_seed

VARIETIES = (1.0, 0.99, 0.98, 0.97, 0.95, 0.9, 0.8, 0.5)  # candidates, most novel first
KEEP = 0.85   # the chosen variety keeps at least this share of the best candidate's coverage
SAMPLES = 8
SEED = 101    # as the smoothing calibration's: not the app's or the evaluation's seed 0
STEPS = 50    # DDIM steps, the app's default
FEET = 1.2    # the highest locked skate ratio the default may have where a kept variety reaches it (issue 17's bar)
TAKE_CHOICE = "novel among the near-best"  # how the kept take was chosen (takes.kept_takes); "coverage" before it


def network_calls(T: int, steps: int = STEPS, varieties=VARIETIES, samples: int = SAMPLES, takes: int = TAKES) -> int:
    """How many batched network calls (batch `samples`) the calibration makes: a variety below 1
    visits its start step and the respaced steps below it (Diffusion.ddim_sample), once per take."""
    ts = respaced_timesteps(T, steps)
    total = 0
    for v in varieties:
        t0 = variety_step(v, T)
        total += steps if t0 is None else 1 + sum(1 for t in ts if t < t0)
    return total * takes


def calibrate_variety(manifest: dict, net, clip_motion: Motion, clip_z: np.ndarray, n: int = SAMPLES,
                      steps: int = STEPS, seed: int = SEED, keep: float = KEEP, varieties=VARIETIES,
                      target: float = TARGET_JITTER, takes: int = TAKES, feet: float = FEET) -> tuple[float, list[list]]:
    """(variety, [[variety, coverage, sigma, [[sigma, jitter ratio], ...], coverage of all takes,
    locked skate ratio or None], ...] for every candidate) for the model of `manifest` run by `net`
    (any net(x, t) -> x0), against
    the training clip `clip_motion` (training fps) whose normalized features are `clip_z`
    (C, clip_frames). Each of the n samples is drawn `takes` times (take j with
    takes.take_seed(seed, j)); each variety's takes are smoothed with their own smallest_sigma
    (jitter ratio <= target), and the coverage is the mean over the samples of their kept take's
    (takes.judge_takes), both against the clip decoded from clip_z, as sampling compares takes
    (takes.takes_reference); the kept takes' skate ratio once their feet are locked against
    clip_motion (locked_skate). The variety is choose(table, keep, skates, feet)."""
    from ..motion.metrics import metric_positions
    from .sample import sample_features, to_motion

    frames = int(manifest["training"]["clip_frames"])
    up = int(manifest["features"]["up_axis"])
    pos_in = metric_positions(clip_motion)
    reference = to_motion(manifest, clip_z, manifest["start"])  # the clip as sampling compares takes with it (takes_reference)
    table = []
    for v in varieties:
        z = np.concatenate([sample_features(manifest, net, n, frames, steps, take_seed(seed, j), variety=v, clip=clip_z)
                            for j in range(takes)])  # (takes * n, C, frames), take-major
        sigma, jitter, motions = smallest_sigma(manifest, z, pos_in, target)
        kept_j, cov = judge_takes(reference, motions, takes, up)
        kept = cov[kept_j, np.arange(n)]
        skate = locked_skate(clip_motion, [motions[j * n + i] for i, j in enumerate(kept_j)], up, pos_in)
        table.append([float(v), round(float(kept.mean()), 4), sigma, jitter, round(float(cov.mean()), 4), skate])
    return choose(table, keep, {row[0]: row[5] for row in table}, feet), table


def locked_skate(clip_motion: Motion, motions: list[Motion], up: int, pos_in: np.ndarray | None = None) -> float | None:
    """The skate ratio (trainer.motion.metrics.skate_ratio, rounded to 4 places) of the motions with
    their feet locked against the clip (trainer.motion.footlock.foot_lock at its default leash; a
    motion the lock leaves as generated counts as generated, as sampling hands it out), or None
    where the lock leaves every motion as generated (no feet found, nothing planted) or the clip's
    planted feet never move (no ratio). pos_in: the clip's metric positions where the caller has them
    (trainer.motion.metrics.metric_positions(clip_motion))."""
    from ..motion.footlock import foot_lock
    from ..motion.metrics import metric_positions, skate_ratio

    outs = [foot_lock(m, clip_motion, up) for m in motions]
    if not any(report.applied for _, report in outs):
        return None
    pos_in = metric_positions(clip_motion) if pos_in is None else pos_in
    ratio = skate_ratio(pos_in, [metric_positions(m) for m, _ in outs], up)
    return None if not np.isfinite(ratio) else round(float(ratio), 4)


def choose(table: list[list], keep: float = KEEP, skates: dict | None = None, feet: float = FEET) -> float:
    """The variety of [[variety, coverage, ...], ...]: of those whose coverage is >= keep * the best
    coverage, the highest whose locked skate ratio (skates: variety -> ratio or None) is <= feet;
    the highest of them all where none is (or no skates are given)."""
    best = max(row[1] for row in table)
    kept = [row[0] for row in table if row[1] >= keep * best]
    planted = [v for v in kept if skates and skates.get(v) is not None and skates[v] <= feet]
    return max(planted or kept)


def calibrate_manifest(manifest: dict, net, clip_motion: Motion, clip_z: np.ndarray,
                       target: float = TARGET_JITTER) -> dict:
    """calibrate_variety with this module's settings, written into `manifest` in place:
    sampling.variety gets the variety, sampling.smoothing_by_variety every candidate's sigma (by
    rising variety), sampling.smoothing the chosen variety's, training.variety_calibration the
    record (returned) and training.smoothing_calibration the chosen variety's jitter table."""
    variety, table = calibrate_variety(manifest, net, clip_motion, clip_z, target=target)
    record = {"keep": KEEP, "samples": SAMPLES, "seed": SEED, "steps": STEPS, "candidates": list(VARIETIES),
              "smoothing": "per variety", "takes": TAKES, "take_choice": TAKE_CHOICE, "variety_coverage": [row[:3] for row in table],
              "all_takes_coverage": [[row[0], row[4]] for row in table],
              "feet": FEET, "variety_skate": [[row[0], row[5]] for row in table]}
    chosen = next(row for row in table if row[0] == variety)
    manifest["sampling"]["variety"] = variety
    manifest["sampling"]["takes"] = TAKES
    manifest["sampling"]["smoothing"] = chosen[2]
    manifest["sampling"]["smoothing_by_variety"] = sorted([row[0], row[2]] for row in table)
    manifest["training"]["variety_calibration"] = record
    manifest["training"]["smoothing_calibration"] = smoothing_record(chosen[3], target, variety)
    return record


def describe(record: dict, variety: float) -> str:
    """One line for the user: the default variety, its coverage and the best one."""
    cov = dict((row[0], row[1]) for row in record["variety_coverage"])
    best_v = max(cov, key=lambda v: (cov[v], v))
    takes = record.get("takes", 1)
    kept = f" (each the kept one of {takes} takes)" if takes > 1 else ""
    line = f"default variety {variety:g}: its samples{kept} each show {cov[variety]:.0%} of the clip's 1-s windows"
    if best_v != variety:
        line += f" (the most any variety tried showed: {cov[best_v]:.0%}, at {best_v:g})"
    return line + _feet_clause(record, variety) + "; 1 = fully new motion, lower = closer to the clip (--variety, the Variety slider)"


def _feet_clause(record: dict, variety: float) -> str:
    """Where the feet moved the default below the coverage rule's choice, or the chosen variety's
    locked feet still slide more than the record's bar: a clause that says so (else "")."""
    skates, feet = dict(record.get("variety_skate") or []), record.get("feet")
    if feet is None or skates.get(variety) is None:
        return ""
    by_coverage = choose(record["variety_coverage"], record["keep"])
    if by_coverage != variety:
        other = skates.get(by_coverage)
        why = ("their feet never stand (the lock finds nothing to hold)" if other is None else
               f"their feet, locked, slide {other:.2f}x the clip's (at most {feet:g} kept)")
        return f"; more novel ones up to {by_coverage:g} show nearly as much, but {why}"
    if skates[variety] > feet:
        return f"; its feet, locked, slide {skates[variety]:.2f}x the clip's (no variety tried keeps them within {feet:g}x)"
    return ""


def is_current(manifest: dict) -> bool:
    """Whether the manifest's variety was calibrated with this module's settings."""
    rec = manifest.get("training", {}).get("variety_calibration") or {}
    return ((rec.get("keep"), rec.get("samples"), rec.get("seed"), rec.get("steps"), rec.get("candidates"),
             rec.get("smoothing"), rec.get("takes", 1), rec.get("take_choice", "coverage"), rec.get("feet")) ==
            (KEEP, SAMPLES, SEED, STEPS, list(VARIETIES), "per variety", TAKES, TAKE_CHOICE, FEET))

"""The model's step count: the fewest network calls of the few-step sampler that keep 50-step DDIM's quality.

How many calls a model needs differs from model to model (issue 16: 8 DDIM steps lose most of the
bundled spider's motion, a flamingo walk scores the same at 8 and 50). After the smoothing and
variety calibrations (trainer.learn.calibrate), calibrate_steps samples SAMPLES motions at the
clip's length the way the app does (the manifest's variety and smoothing) for each of its own
SEEDS (not the app's or the evaluation's seed 0) with the reference, 50-step DDIM, then with
DPM-Solver++(2M) (trainer/learn/solvers.py) at each count in CANDIDATES, fewest first, and scores
every set against the clip (trainer.motion.metrics.score). A count passes when its scores are
within TOLERANCE of the reference's (within_tolerance) on every seed; it keeps the first count
that passes and whose next candidate passes too, so a count that passes by luck of one set of
samples is not taken; when none does, the reference itself: manifest sampling.sampler "ddim",
sampling.steps 50.

Why two seeds: the tolerance is about the size of the scores' sampling noise. On the crab, one
seed of 8 samples took 8 calls (global diversity 3.5 % above the reference's), another 15, a
third 10; the 8 calls' diversity was 11 % above the reference on 24 samples of a fourth seed
(docs/steps.md). Requiring both seeds costs at most twice the calibration's network calls.

    python -m trainer calibrate DIR   # redoes it with the smoothing and the variety, in place

trainer.learn.calibrate.is_current does not look at this calibration (is_current here does), so
models calibrated before it existed are not recalibrated by the evaluation; they sample with 50
DDIM steps (no sampling.sampler) until `calibrate` is run on them.
"""
from __future__ import annotations

import numpy as np

from ..motion.motion import Motion
from .sdedit import variety_step
from .solvers import network_calls as sampler_calls

CANDIDATES = (4, 6, 8, 10, 15, 20, 30, 50)  # DPM-Solver++(2M) network calls, fewest first
SAMPLER = "dpmpp2m"
REFERENCE = ("ddim", 50)  # the sampler the quality goal of docs/quality.md was met with
SAMPLES = 8   # per seed, as the smoothing and variety calibrations
SEEDS = (101, 102)  # 101 is theirs too; neither is the app's or the evaluation's seed 0
# Largest differences from the reference: coverage (absolute), global diversity (relative), jitter ratio (absolute).
TOLERANCE = {"coverage": 0.03, "global_diversity": 0.05, "jitter_ratio": 0.1}


def within_tolerance(ref: dict, s: dict, tol: dict = TOLERANCE) -> bool:
    """Whether the scores s (trainer.motion.metrics.score's keys) are within tol of ref's."""
    return (abs(s["coverage"] - ref["coverage"]) <= tol["coverage"]
            and abs(s["global_diversity"] - ref["global_diversity"]) <= tol["global_diversity"] * abs(ref["global_diversity"])
            and abs(s["jitter_ratio"] - ref["jitter_ratio"]) <= tol["jitter_ratio"])


def network_calls(T: int, variety: float = 1.0, candidates=CANDIDATES, seeds=SEEDS) -> int:
    """Batched network calls (batch SAMPLES) of a whole calibration, the most it can make: for
    each seed the reference once, then every candidate."""
    t0 = variety_step(variety, T)
    per_seed = sampler_calls(REFERENCE[0], T, REFERENCE[1], t0) + sum(sampler_calls(SAMPLER, T, k, t0) for k in candidates)
    return len(seeds) * per_seed


def scores_of(manifest: dict, net, clip_motion: Motion, sampler: str, steps: int, n: int, seed: int,
              variety: float, clip_z: np.ndarray | None) -> dict:
    """coverage, global_diversity, jitter_ratio, skate_ratio (floats) of n samples of `seed` at the
    clip's length with this sampler and step count, smoothed with the manifest's sampling.smoothing."""
    from ..motion.metrics import score
    from .sample import sample_motions

    frames = int(manifest["training"]["clip_frames"])
    motions = sample_motions(manifest, net, n, frames, steps, seed, mode=sampler, variety=variety, clip=clip_z)
    s = score(clip_motion, motions, manifest["features"]["up_axis"])
    return {k: float(s[k]) for k in ("coverage", "global_diversity", "jitter_ratio", "skate_ratio")}


def calibrate_steps(manifest: dict, net, clip_motion: Motion, clip_z: np.ndarray | None = None, n: int = SAMPLES,
                    seeds=SEEDS, candidates=CANDIDATES) -> tuple[str, int, dict]:
    """(sampler, steps, record) for the model of `manifest` run by `net` (any net(x, t) -> x0)
    against its training clip (training fps) with normalized features clip_z (C, clip_frames; None:
    from pure noise). record: the settings, the reference's scores per seed and [steps, calls,
    scores per seed, ok] per candidate tried (it stops once a count and the next one pass); a
    seed's candidates after its first miss are not sampled (the count fails anyway)."""
    from .sample import default_variety

    variety = default_variety(manifest, clip_z is not None)
    T = int(manifest["diffusion"]["timesteps"])
    t0 = variety_step(variety, T)
    rounded = lambda sc: {key: round(v, 4) for key, v in sc.items()}  # noqa: E731
    refs = [scores_of(manifest, net, clip_motion, *REFERENCE, n, seed, variety, clip_z) for seed in seeds]
    table = []
    for k in candidates:
        per_seed, ok = [], True
        for seed, ref in zip(seeds, refs):
            s = scores_of(manifest, net, clip_motion, SAMPLER, k, n, seed, variety, clip_z)
            per_seed.append(rounded(s))
            if not within_tolerance(ref, s):
                ok = False
                break
        table.append([k, sampler_calls(SAMPLER, T, k, t0), per_seed, ok])
        if len(table) >= 2 and table[-2][3] and ok:
            break  # a count and the next one passed
    record = {"sampler": SAMPLER, "reference": list(REFERENCE), "samples": n, "seeds": list(seeds), "variety": variety,
              "candidates": list(candidates), "tolerance": dict(TOLERANCE),
              "reference_scores": [rounded(r) for r in refs], "steps_calls_scores_ok": table}
    return (*chosen(record), record)


def chosen(record: dict) -> tuple[str, int]:
    """(sampler, steps) a calibration record says: its first count that passed with the next one
    (or the last candidate, passing, which has no next one to confirm it), else the reference.
    A model whose default became its distilled student keeps this record, so it still says what
    the solver's count is."""
    table = record.get("steps_calls_scores_ok") or []
    for row, after in zip(table, table[1:]):
        if row[3] and after[3]:
            return record["sampler"], int(row[0])
    if table and table[-1][3] and table[-1][0] == record["candidates"][-1]:
        return record["sampler"], int(table[-1][0])
    return REFERENCE[0], int(REFERENCE[1])


def calibrate_manifest(manifest: dict, net, clip_motion: Motion, clip_z: np.ndarray | None = None) -> dict:
    """calibrate_steps written into `manifest` in place: sampling.sampler and sampling.steps, and
    training.steps_calibration (the record, returned)."""
    sampler, steps, record = calibrate_steps(manifest, net, clip_motion, clip_z)
    manifest["sampling"]["sampler"] = sampler
    manifest["sampling"]["steps"] = int(steps)
    manifest["training"]["steps_calibration"] = record
    return record


def is_current(manifest: dict) -> bool:
    """Whether the manifest's step count was calibrated with the current settings."""
    rec = manifest.get("training", {}).get("steps_calibration") or {}
    return ((rec.get("sampler"), rec.get("reference"), rec.get("samples"), rec.get("seeds"), rec.get("candidates"),
             rec.get("tolerance")) == (SAMPLER, list(REFERENCE), SAMPLES, list(SEEDS), list(CANDIDATES), TOLERANCE))


def describe(record: dict, sampler: str, steps: int) -> str:
    """One line for the user: the count chosen, or that none kept the reference's quality."""
    if sampler == record["sampler"]:
        seeds = " and ".join(str(x) for x in record["seeds"])
        return (f"steps: {sampler} with {steps} network calls keeps the quality of {record['reference'][1]}-step "
                f"{record['reference'][0]} (seeds {seeds}, {record['samples']} samples each)")
    return (f"steps: no count of {record['sampler']} up to {record['candidates'][-1]} kept the quality of the reference, "
            f"which stays the default ({steps}-step {sampler})")

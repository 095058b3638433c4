"""Output smoothing matched to the clip: the sigma that manifest.sampling.smoothing gets.

The final x0 of the sampler carries frame-to-frame noise the clip does not have, and how much
depends on the clip, the receptive field and the variety: a short view (a clip that repeats
itself, see trainer.motion.repetition) gives the jerkiest samples, and a start from the clip
noised less (a variety below 1) gives smoother ones. After training, the smoothing is chosen
from samples made the way the app makes them (50 DDIM steps, the clip's length) with a seed of
its own (SEED: the app's default seed and the evaluation's are 0, so calibrating on seed 0
would fit the smoothing to the very samples that are then scored): smallest_sigma smooths them
with each candidate sigma (trainer.learn.smoothing) and keeps the smallest whose jitter ratio
(trainer.motion.metrics.jitter_ratio: mean joint acceleration, samples over clip) is at most
TARGET_JITTER, i.e. samples as smooth as the clip itself. The network is run once per variety;
only the cheap smoothing and FK are repeated per candidate.

For a model folder with the clip's features, trainer.learn.calibrate_variety does this at every
variety it tries (manifest sampling.smoothing_by_variety, so the Variety slider and --variety
get the smoothing their samples need; one sigma for all made the samples of a low variety too
smooth: docs/quality.md) and chooses the default variety; sampling.smoothing is that variety's
sigma. Without the clip's features sampling always starts from noise, and calibrate_smoothing
does it at variety 1 alone.

    python -m trainer calibrate DIR [--target 1.0]   # redo both for a model folder, in place
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..motion.motion import Motion

SIGMAS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)  # candidates, frames (a kick with --drop-path 0.5 needed 5)
TARGET_JITTER = 1.0
SAMPLES = 8   # 3 (with seed 0) let other seeds come out jerkier: the walk's seed 1 had ratio 1.33 for 1.10
SEED = 101


def smallest_sigma(manifest: dict, z, pos_in, target: float = TARGET_JITTER,
                   sigmas=SIGMAS) -> tuple[float, list[list[float]], list[Motion]]:
    """(sigma, [[sigma, jitter ratio], ...] up to it, the samples decoded with it) for sampled
    features z (n, C, frames) against the clip's metric positions pos_in
    (trainer.motion.metrics.metric_positions): the smallest candidate whose smoothed samples'
    jitter ratio is at most target, the largest when none is."""
    from ..motion.metrics import jitter_ratio, metric_positions
    from .sample import to_motion
    from .smoothing import smooth_time

    table = []
    for s in sigmas:
        zs = smooth_time(z, s)
        motions = [to_motion(manifest, zs[b]) for b in range(len(z))]
        ratio = jitter_ratio(pos_in, [metric_positions(m) for m in motions])
        table.append([float(s), round(float(ratio), 4)])
        if ratio <= target:
            break
    return float(s), table, motions


def calibrate_smoothing(manifest: dict, net, clip_motion: Motion, n: int = SAMPLES, steps: int = 50, seed: int = SEED,
                        target: float = TARGET_JITTER, sigmas=SIGMAS) -> tuple[float, list[list[float]]]:
    """smallest_sigma of n samples from pure noise (variety 1) of the model of `manifest` run by
    `net` (trainer.learn.sample.OnnxNet or any net(x, t) -> x0) against the training clip (at
    training fps)."""
    from ..motion.metrics import metric_positions
    from .sample import sample_features

    frames = int(manifest["training"]["clip_frames"])
    z = sample_features(manifest, net, n, frames, steps, seed)
    sigma, table, _ = smallest_sigma(manifest, z, metric_positions(clip_motion), target, sigmas)
    return sigma, table


def smoothing_record(table: list[list[float]], target: float, variety: float = 1.0) -> dict:
    """training.smoothing_calibration: the settings and the [sigma, jitter ratio] table of the
    variety whose sigma sampling.smoothing holds."""
    return {"target_jitter_ratio": target, "samples": SAMPLES, "seed": SEED, "candidates": list(SIGMAS),
            "variety": variety, "sigma_jitter_ratio": table}


def calibrate_manifest(manifest: dict, net, clip_motion: Motion, target: float = TARGET_JITTER,
                       clip_z=None) -> dict:
    """The smoothing, written into `manifest` in place: given the clip's normalized features clip_z
    (C, clip_frames), per variety with the default variety (trainer.learn.calibrate_variety);
    without them, calibrate_smoothing at variety 1. sampling.smoothing gets the default variety's
    sigma, training.smoothing_calibration its record (returned). Then the step count
    (trainer.learn.calibrate_steps)."""
    if clip_z is not None:
        from . import calibrate_variety

        calibrate_variety.calibrate_manifest(manifest, net, clip_motion, clip_z, target)
        record = manifest["training"]["smoothing_calibration"]
    else:
        sigma, table = calibrate_smoothing(manifest, net, clip_motion, target=target)
        record = smoothing_record(table, target)
        manifest["sampling"]["smoothing"] = sigma
        manifest["sampling"].pop("smoothing_by_variety", None)
        manifest["training"]["smoothing_calibration"] = record
    from . import calibrate_steps  # then the fewest network calls that keep 50-step DDIM's quality

    calibrate_steps.calibrate_manifest(manifest, net, clip_motion, clip_z)
    return record


def describe(record: dict) -> str:
    """One line for the user: the sigma chosen and its jitter ratio, or that none reached the target."""
    sigma, ratio = record["sigma_jitter_ratio"][-1]
    target = record["target_jitter_ratio"]
    at = f" at variety {record['variety']:g}" if record.get("variety", 1.0) != 1.0 else ""
    if ratio <= target:
        return f"output smoothing{at}: sigma {sigma:g} frames (jitter ratio {ratio:.2f} of the clip's, target {target:g})"
    return (f"output smoothing{at}: sigma {sigma:g} frames, the largest tried, leaves the samples jerkier than the "
            f"target (jitter ratio {ratio:.2f} of the clip's, target {target:g})")


def describe_calibration(manifest: dict) -> list[str]:
    """The lines the user reads after a calibration: the smoothing, the variety (where there were
    clip features to calibrate it), the step count."""
    from .calibrate_steps import chosen, describe as describe_steps
    from .calibrate_variety import describe as describe_variety

    tr, sampling = manifest["training"], manifest["sampling"]
    lines = [describe(tr["smoothing_calibration"])]
    if "variety_calibration" in tr:
        lines.append(describe_variety(tr["variety_calibration"], sampling["variety"]))
    # the count the step calibration chose (a distilled student, the default since, has its own line)
    return lines + [describe_steps(tr["steps_calibration"], *chosen(tr["steps_calibration"]))]


def is_current(manifest: dict, target: float = TARGET_JITTER) -> bool:
    """Whether the manifest's smoothing (and, for a folder with clip features, its variety and the
    smoothing per variety) was calibrated with the current settings."""
    from . import calibrate_variety

    rec = manifest.get("training", {}).get("smoothing_calibration") or {}
    has_clip = bool((manifest.get("clip") or {}).get("features"))
    return ((rec.get("target_jitter_ratio"), rec.get("samples"), rec.get("seed"), rec.get("candidates"))
            == (target, SAMPLES, SEED, list(SIGMAS))) and (not has_clip or calibrate_variety.is_current(manifest))


def recalibrate(model_dir: str | Path, target: float = TARGET_JITTER) -> dict:
    """Calibrate the model folder's smoothing again (against its clip.bvh) and rewrite its
    manifest.json atomically; returns the new manifest."""
    from ..motion.bvh import read_bvh
    from ..errors import UserError
    from ..io_utils import atomic_write_json
    from .manifest import load_model_dir
    from .sample import OnnxNet, clip_features

    if not target > 0:
        raise UserError(f"--target: expected a jitter ratio > 0, got {target:g}")
    manifest, onnx_path = load_model_dir(model_dir)
    name = (manifest.get("clip") or {}).get("bvh")
    clip = Path(model_dir) / (name or "clip.bvh")
    if not clip.is_file():
        raise UserError(f"{clip}: the training clip is missing from the model folder, and the calibration "
                        f"compares samples with it" + ("" if name else " (the manifest has no clip.bvh field)"))
    net, motion, clip_z = OnnxNet(onnx_path), read_bvh(str(clip)), clip_features(model_dir, manifest)
    calibrate_manifest(manifest, net, motion, target, clip_z)
    from .distill_model import recheck  # a distilled student is checked against the new settings

    line = recheck(model_dir, manifest, net, motion, clip_z)
    atomic_write_json(Path(model_dir) / "manifest.json", manifest)
    if line:
        print(line)
    return manifest


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model_dir", help="a model folder (model.onnx, manifest.json, clip.bvh)")
    p.add_argument("--target", type=float, default=TARGET_JITTER,
                   help=f"largest jitter ratio, samples over clip (default {TARGET_JITTER})")


def run(args: argparse.Namespace) -> int:
    m = recalibrate(args.model_dir, args.target)
    table = m["training"]["smoothing_calibration"]["sigma_jitter_ratio"]
    print("  ".join(f"sigma {s:g}: {r:.2f}" for s, r in table))
    print("\n".join(describe_calibration(m)))
    line = f"{Path(args.model_dir) / 'manifest.json'}: sampling.smoothing = {m['sampling']['smoothing']:g}"
    if "variety_calibration" in m["training"]:
        line += f", sampling.variety = {m['sampling']['variety']:g}"
    print(line + f", sampling.sampler = {m['sampling']['sampler']}, sampling.steps = {m['sampling']['steps']}")
    return 0

"""The distill command: a model folder's few-step student, trained, checked and adopted.

    python -m trainer distill DIR [--steps 8] [--minutes 4] [--substeps 6] [--seed 0] [--threads 2]

Reads the folder's network back into torch (trainer.learn.onnx_weights: no checkpoint needed, so
the bundled models and any folder someone was given can be distilled), trains the student for
--minutes of wall time (trainer.learn.distill), exports it as student.onnx, and checks it the
way the step calibration checks a count (trainer.learn.calibrate_steps): SAMPLES motions at the
clip's length for each of SEEDS, at the model's variety and smoothing, scored against the clip
next to the same seeds' 50-step DDIM with the folder's own network; the student passes when every
seed is within the calibration's TOLERANCE. A student that passes with fewer network calls than
the folder's calibrated sampler becomes the default (manifest sampling.sampler "distilled",
sampling.steps its steps); one that fails, or saves nothing, is not kept: the folder stays as it
was and the command says which score missed. Files are written atomically, student first.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..errors import UserError
from . import distill
from .calibrate_steps import REFERENCE, SAMPLES, TOLERANCE, chosen, scores_of, within_tolerance
from .solvers import network_calls

STUDENT_FILE = "student.onnx"
SEEDS = (101, 102, 103)  # the step calibration's two seeds and one more: a single count has no next count to confirm it


def check_student(manifest: dict, teacher, student, clip_motion, clip_z: np.ndarray | None, steps: int,
                  n: int = SAMPLES, seeds=SEEDS) -> dict:
    """Scores of the student (DDIM over `steps` with the `student` net) and of the reference
    (50-step DDIM with `teacher`) per seed; record {"ok", "steps", "seeds", "samples", "tolerance",
    "reference_scores", "student_scores", "misses"}. `manifest` needs model.student set."""
    from .sample import default_variety

    variety = default_variety(manifest, clip_z is not None)
    rounded = lambda sc: {k: round(v, 4) for k, v in sc.items()}  # noqa: E731
    refs, students, misses = [], [], []
    for seed in seeds:
        ref = scores_of(manifest, teacher, clip_motion, *REFERENCE, n, seed, variety, clip_z)
        got = scores_of(manifest, student, clip_motion, "distilled", steps, n, seed, variety, clip_z)
        refs.append(rounded(ref))
        students.append(rounded(got))
        if not within_tolerance(ref, got):
            misses.append(f"seed {seed}: " + ", ".join(
                f"{k} {got[k]:.4g} against {ref[k]:.4g}" for k in ("coverage", "global_diversity", "jitter_ratio")))
    return {"ok": not misses, "steps": int(steps), "seeds": list(seeds), "samples": n, "variety": variety,
            "tolerance": dict(TOLERANCE), "reference_scores": refs, "student_scores": students, "misses": misses}


def adopt(manifest: dict, record: dict) -> bool:
    """Make the student the default sampler in `manifest` (in place) when it passed and makes fewer
    network calls than the folder's calibrated sampler; returns whether it did."""
    sampling = manifest.setdefault("sampling", {})
    T = int(manifest["diffusion"]["timesteps"])
    from .sdedit import variety_step

    t0 = variety_step(record["variety"], T)
    own, own_steps = without_student(manifest)
    before = network_calls(own, T, own_steps, t0)
    after = network_calls("distilled", T, record["steps"], t0)
    record["calls"], record["calls_before"], record["sampler_before"] = after, before, [own, own_steps]
    if record["ok"] and after < before:
        sampling["sampler"], sampling["steps"] = "distilled", int(record["steps"])
        sampling["solver"] = {"sampler": own, "steps": int(own_steps)}  # what the folder runs without its student
        return True
    if sampling.get("sampler") == "distilled":
        sampling["sampler"], sampling["steps"] = own, own_steps
    sampling.pop("solver", None)
    return False


def without_student(manifest: dict) -> tuple[str, int]:
    """The sampler and steps the folder samples with when it has no student: its sampling.sampler
    and steps, or, when that is the student, what its step calibration chose
    (trainer.learn.calibrate_steps.chosen; the reference without a calibration)."""
    sampling = manifest.get("sampling", {})
    own = sampling.get("sampler", "ddim")
    if own != "distilled":
        return own, int(sampling.get("steps", 50))
    cal = manifest["training"].get("steps_calibration")
    return chosen(cal) if cal else (REFERENCE[0], int(REFERENCE[1]))


def describe(record: dict, adopted: bool) -> str:
    """One line for the user."""
    head = f"student: {record['steps']} DDIM steps ({record['calls']} network calls)"
    if adopted:
        return (f"{head} keeps the quality of 50-step DDIM on seeds {', '.join(map(str, record['seeds']))}; it is the "
                f"default sampler now (was {record['sampler_before'][0]} with {record['calls_before']} calls)")
    if not record["ok"]:
        return f"{head} is not kept: outside the tolerance of 50-step DDIM on " + "; ".join(record["misses"])
    return f"{head} is not kept: it saves no calls over {record['sampler_before'][0]} with {record['calls_before']}"


def recheck(model_dir, manifest: dict, teacher, clip_motion, clip_z: np.ndarray | None) -> str | None:
    """After a recalibration (trainer.learn.calibrate.recalibrate, which sets the step count
    again): the folder's student checked again against the new settings and adopted or not, in
    `manifest` in place; the line to print, or None when the folder has no student."""
    from .sample import OnnxNet

    student = manifest["model"].get("student")
    if not student:
        return None
    path = Path(model_dir) / student["file"]
    if not path.is_file():
        raise UserError(f"{path}: the student network manifest model.student names is missing")
    record = check_student(manifest, teacher, OnnxNet(path), clip_motion, clip_z, int(student["steps"]))
    old = manifest["training"].get("distillation") or {}
    record = {**{k: v for k, v in old.items() if k not in record}, **record}
    adopted = adopt(manifest, record)
    manifest["training"]["distillation"] = record
    return describe(record, adopted)


def distill_model_dir(model_dir, steps: int = distill.STEPS, minutes: float = distill.MINUTES,
                      substeps: int = distill.SUBSTEPS, seed: int = 0, threads: int = 0,
                      progress: bool = True, max_steps: int = 0) -> tuple[dict, dict, bool]:
    """Distill, check and (when it passes) adopt the folder's student; (manifest, record, adopted).
    max_steps: stop after this many distillation steps instead of after `minutes` (0: the clock)."""
    import torch

    from ..io_utils import atomic_write_bytes, atomic_write_json
    from ..motion.bvh import read_bvh
    from .diffusion import Diffusion
    from .export import export_onnx
    from .manifest import load_model_dir, validate_manifest
    from .onnx_weights import denoiser_from_onnx
    from .sample import OnnxNet, clip_features

    folder = Path(model_dir)
    manifest, onnx_path = load_model_dir(folder)
    T = int(manifest["diffusion"]["timesteps"])
    if steps and not 2 <= steps <= T:
        raise UserError(f"--steps is {steps}, expected 0 (auto) or a whole number from 2 to {T} (diffusion.timesteps)")
    if substeps < 0:
        raise UserError(f"--substeps is {substeps}, expected 0 (auto) or more")
    if not minutes > 0:
        raise UserError(f"--minutes is {minutes:g}, expected more than 0")
    z = clip_features(folder, manifest)
    if z is None:
        raise UserError(f"{folder}: the distillation trains on the clip's features (manifest clip.features, clip.f32), "
                        f"which this folder lacks")
    clip_bvh = folder / (manifest.get("clip") or {}).get("bvh", "clip.bvh")
    if not clip_bvh.is_file():
        raise UserError(f"{clip_bvh}: the training clip is missing; the student is checked against it")
    if threads:
        torch.set_num_threads(threads)
    teacher, cfg = denoiser_from_onnx(manifest, onnx_path)
    diff = Diffusion.from_json(manifest["diffusion"])
    crop = int(manifest["training"].get("crop_frames") or 64)
    from .sample import default_variety
    from .sdedit import variety_step

    t_start = variety_step(default_variety(manifest, True), diff.T)  # the default variety's first step (None: noise)
    if not steps:  # half the calls of the sampler the step calibration chose
        own = without_student(manifest)
        calls = network_calls(own[0], T, own[1], t_start)
        steps = distill.auto_steps(calls)
        if network_calls("distilled", T, steps, t_start) >= calls:
            raise UserError(f"{folder}: its calibrated sampler ({own[0]}, {calls} network calls) is as fast as a "
                            f"{steps}-step student would be; nothing to distill (give --steps to try anyway)")
    substeps = substeps or distill.auto_substeps(steps)
    d = distill.Distiller(teacher, diff, z.astype(np.float32), crop, steps, substeps, seed, t_start=t_start)
    t0 = time.monotonic()
    d.fit(minutes, max_steps=max_steps, progress=progress)
    onnx_bytes, _ = export_onnx(d.ema, int(manifest["features"]["num_channels"]), cfg)
    trial = dict(manifest, model=dict(manifest["model"], student={"file": STUDENT_FILE, "steps": int(steps),
                                                                  "substeps": int(substeps)}))
    record = check_student(trial, OnnxNet(onnx_path), OnnxNet(onnx_bytes), read_bvh(str(clip_bvh)),
                           z.astype(np.float64), steps)
    record.update(distill_steps=d.step_count, seconds=round(time.monotonic() - t0, 1), substeps=int(substeps),
                  minutes=float(minutes), max_steps=int(max_steps), seed=int(seed),
                  final_loss=float(np.mean(d.losses[-50:])), t_start=t_start)
    adopted = adopt(trial, record)
    out = trial if adopted else manifest
    out = dict(out, training=dict(out["training"], distillation=record))
    if adopted:
        validate_manifest(out, str(folder / "manifest.json"))
        atomic_write_bytes(folder / STUDENT_FILE, onnx_bytes)
    atomic_write_json(folder / "manifest.json", out)
    return out, record, adopted


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model_dir", help="a model folder (manifest.json, model.onnx, clip.bvh, clip.f32)")
    p.add_argument("--steps", type=int, default=distill.STEPS,
                   help="the student's DDIM steps (network calls from noise); 0 = half the calls of the calibrated sampler, at least 4")
    p.add_argument("--minutes", type=float, default=distill.MINUTES, help="wall-clock budget of the distillation")
    p.add_argument("--substeps", type=int, default=distill.SUBSTEPS,
                   help=f"teacher DDIM steps per student step; 0 = about {distill.TEACHER_STEPS} teacher steps in all")
    p.add_argument("--max-steps", type=int, default=0, help="stop after this many steps instead (0 = only the time budget)")
    p.add_argument("--seed", type=int, default=0, help="seeds the crops, steps and noise")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch's default)")


def run(args: argparse.Namespace) -> int:
    if args.max_steps < 0:
        raise UserError(f"--max-steps is {args.max_steps}, expected 0 (time only) or more")
    manifest, record, adopted = distill_model_dir(args.model_dir, args.steps, args.minutes, args.substeps,
                                                  args.seed, args.threads, max_steps=args.max_steps)
    print(f"distilled {record['distill_steps']} steps in {record['seconds']:.0f} s, loss {record['final_loss']:.2e}")
    print(describe(record, adopted))
    s = manifest["sampling"]
    print(f"{Path(args.model_dir) / 'manifest.json'}: sampling.sampler = {s.get('sampler', 'ddim')}, "
          f"sampling.steps = {s.get('steps', 50)}")
    return 0

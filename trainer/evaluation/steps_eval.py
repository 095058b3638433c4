"""Quality against network calls: DDIM and DPM-Solver++(2M) at 4 to 50 calls on the evaluation models,
and each model's distilled student (trainer.learn.distill) where its folder has one.

    python -m trainer steps-eval [--models DIR ...] [--n 5] [--seed 0] [--reuse]

For each model folder (default: the newest finished model of each of EVAL_CLIPS under
runs/evaluate/, and the bundled spider; all read only), samples n motions at the clip's length
with the model's default variety and smoothing (trainer.learn.sample.default_variety, manifest
sampling.smoothing) with each sampler at each count of CALLS, scores them against the folder's
clip.bvh (trainer.motion.metrics.score) and checks them against 50-step DDIM with the tolerance of
trainer.learn.calibrate_steps; then the step count that calibration gives each model (calibration()),
checked again against 50-step DDIM on 24 samples of seed 1 (check()). Writes docs/steps/results.json after every model (--reuse keeps
the models already in it) and then docs/steps.md and one plot per model (trainer.evaluation.steps_doc).
The sampling wall time of each run (onnxruntime, one thread) is kept beside its scores.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from ..io_utils import atomic_write_json
from .evaluate import TUNED_CLIPS

EVAL_CLIPS = tuple(Path(c).stem for c in TUNED_CLIPS)  # the four evaluation clips, as model folder prefixes
SPIDER = Path("web/public/models/spider")
CALLS = (4, 6, 8, 10, 15, 20, 30, 50)
SAMPLERS = ("ddim", "dpmpp2m")
OUT = Path("docs/steps")


def newest_model(clip: str, root: Path = Path("runs/evaluate")) -> Path | None:
    """The most recently written finished model folder (model.onnx, manifest.json, clip.bvh) of a clip."""
    done = [d / "model" for d in root.glob(f"{clip}-*") if all((d / "model" / f).is_file()
                                                                for f in ("model.onnx", "manifest.json", "clip.bvh"))]
    return max(done, key=lambda d: (d / "manifest.json").stat().st_mtime, default=None)


def default_models() -> list[Path]:
    return [m for m in (newest_model(c) for c in EVAL_CLIPS) if m is not None] + [SPIDER]


def open_model(model_dir: Path):
    """(manifest, net, clip motion, normalized clip features or None, default variety, student net
    or None) of a model folder, its network and its distilled student's (trainer.learn.distill) on
    onnxruntime with one thread."""
    from ..learn.manifest import load_model_dir
    from ..learn.sample import OnnxNet, clip_features, default_variety
    from ..motion.bvh import read_bvh

    manifest, onnx_path = load_model_dir(model_dir)
    net = OnnxNet(Path(onnx_path).read_bytes(), threads=1)  # read once: a folder swapped meanwhile does not matter
    clip_z = clip_features(model_dir, manifest)
    clip = read_bvh(str(Path(model_dir) / "clip.bvh"))
    student = manifest["model"].get("student")
    student_net = OnnxNet((Path(model_dir) / student["file"]).read_bytes(), threads=1) if student else None
    return manifest, net, clip, clip_z, default_variety(manifest, clip_z is not None), student_net


def measure(model_dir: Path, n: int, seed: int) -> dict:
    """Every sampler at every count of CALLS on one model: {"model", "variety", "smoothing",
    "clip_frames", "runs": [{"sampler", "steps", "calls", "seconds", scores..., "ok"}]}, "ok" being
    within the tolerance of the (ddim, 50) run."""
    from ..learn.calibrate_steps import scores_of, within_tolerance
    from ..learn.sdedit import variety_step
    from ..learn.solvers import network_calls

    from .steps_doc import machine_line

    machine = machine_line()
    manifest, net, clip, clip_z, variety, student_net = open_model(model_dir)
    t0 = variety_step(variety, manifest["diffusion"]["timesteps"])
    runs = []
    plan = [(sampler, k) for sampler in SAMPLERS for k in CALLS]
    if student_net is not None:  # the distilled student at the one count it was trained for
        plan.append(("distilled", int(manifest["model"]["student"]["steps"])))
    for sampler, k in plan:
        start = time.monotonic()
        s = scores_of(manifest, student_net if sampler == "distilled" else net, clip, sampler, k, n, seed, variety, clip_z)
        runs.append({"sampler": sampler, "steps": k, "calls": network_calls(sampler, manifest["diffusion"]["timesteps"], k, t0),
                     "seconds": round(time.monotonic() - start, 3), **{key: round(v, 5) for key, v in s.items()}})
        print(f"{model_dir}: {sampler} {k}: {runs[-1]}", flush=True)
    ref = next(r for r in runs if (r["sampler"], r["steps"]) == ("ddim", 50))
    for r in runs:
        r["ok"] = within_tolerance(ref, r)
    return {"model": os.fspath(model_dir), "machine": machine, "variety": variety, "smoothing": manifest.get("sampling", {}).get("smoothing", 0.0),
            "clip_frames": manifest["training"]["clip_frames"], "runs": runs}


def calibration(model_dir: Path) -> dict:
    """The step count trainer.learn.calibrate_steps gives the model (its own seeds 101 and 102, 8 samples each):
    read from the manifest when it was calibrated with the current settings, else computed here
    and not written (the evaluation's models stay as they are). {"sampler", "steps", "source"}."""
    from ..learn import calibrate_steps
    from ..learn.manifest import load_model_dir
    from ..learn.sample import OnnxNet, clip_features
    from ..motion.bvh import read_bvh

    manifest, onnx_path = load_model_dir(model_dir)
    if calibrate_steps.is_current(manifest):
        solver = list(calibrate_steps.chosen(manifest["training"]["steps_calibration"]))
        return {"sampler": manifest["sampling"]["sampler"], "steps": manifest["sampling"]["steps"], "source": "manifest",
                "solver": solver}
    net = OnnxNet(Path(onnx_path).read_bytes(), threads=1)
    sampler, steps, record = calibrate_steps.calibrate_steps(manifest, net, read_bvh(str(Path(model_dir) / "clip.bvh")),
                                                             clip_features(model_dir, manifest))
    return {"sampler": sampler, "steps": steps, "source": "computed by steps-eval, not written to the manifest",
            "table": record["steps_calls_scores_ok"]}


CHECK_SAMPLES, CHECK_SEED = 24, 1  # the calibrated count checked again on more samples, a seed neither side used


def check(model_dir: Path, cal: dict, n: int = CHECK_SAMPLES, seed: int = CHECK_SEED) -> dict:
    """The calibrated count against 50-step DDIM on n samples of `seed` (five samples move a short
    clip's mean coverage by more than the tolerance when one sample changes which part of the clip
    it shows, so the seed-0 verdict of measure() flips with the sample count): {"n", "seed",
    "reference", "calibrated" (scores), "ok"}."""
    from ..learn.calibrate_steps import REFERENCE, scores_of, within_tolerance

    manifest, net, clip, clip_z, variety, student_net = open_model(model_dir)
    ref = scores_of(manifest, net, clip, *REFERENCE, n, seed, variety, clip_z)
    at = scores_of(manifest, student_net if cal["sampler"] == "distilled" else net, clip, cal["sampler"],
                   int(cal["steps"]), n, seed, variety, clip_z)
    return {"n": n, "seed": seed, "reference": {k: round(v, 5) for k, v in ref.items()},
            "calibrated": {k: round(v, 5) for k, v in at.items()}, "ok": within_tolerance(ref, at)}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--models", nargs="*", default=None,
                   help="model folders (default: the newest model of each evaluation clip under runs/evaluate, and the spider)")
    p.add_argument("--n", type=int, default=5, help="motions per run")
    p.add_argument("--seed", type=int, default=0, help="sampling seed")
    p.add_argument("--reuse", action="store_true", help="keep the models already in docs/steps/results.json")
    p.add_argument("--out", default=str(OUT), help="folder of results.json and the plots; the tables go to OUT.md")


def run(args: argparse.Namespace) -> int:
    from . import steps_doc

    out = Path(args.out)
    results_path = out / "results.json"
    done = json.loads(results_path.read_text())["models"] if args.reuse and results_path.is_file() else []
    have = {r["model"] for r in done}
    models = [Path(m) for m in args.models] if args.models else default_models()
    meta = {"n": args.n, "seed": args.seed, "calls": list(CALLS), "samplers": list(SAMPLERS)}
    for m in models:
        if os.fspath(m) in have:
            continue
        done.append(measure(m, args.n, args.seed))
        atomic_write_json(results_path, {**meta, "models": done})
    for entry in done:
        if "calibration" not in entry:
            entry["calibration"] = calibration(Path(entry["model"]))
            print(f"{entry['model']}: calibrated {entry['calibration']['sampler']} {entry['calibration']['steps']}", flush=True)
            atomic_write_json(results_path, {**meta, "models": done})
        if "check" not in entry:
            entry["check"] = check(Path(entry["model"]), entry["calibration"])
            print(f"{entry['model']}: check on {CHECK_SAMPLES} samples: {entry['check']}", flush=True)
            atomic_write_json(results_path, {**meta, "models": done})
    atomic_write_json(results_path, {**meta, "models": done})
    steps_doc.write(json.loads(results_path.read_text()), out)
    print(f"wrote {results_path}, {out}.md and its plots")
    return 0

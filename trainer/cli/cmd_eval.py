"""The eval command: sample a model and score the samples against its training clip.

    python -m trainer eval DIR INPUT.bvh [--n 5] [--steps 50] [--seed 0] [--baselines] [--json PATH]

DIR is an exported model folder (manifest.json + model.onnx). The input clip is resampled to the
model's frame rate (manifest frame_time), as the trainer did, and n samples are generated at 1x
and at 2x its length (trainer.learn.sample.generate) and scored by trainer.evaluation.scoring.
With --baselines the copy and re-cut baselines (trainer.evaluation.baselines) are scored in the
same table. The same samples with their feet locked against the input (shared/FOOTLOCK.md) are
scored too, as the rows "model, feet locked", unless --no-foot-lock.
"""
from __future__ import annotations

import argparse
import json
import os

from ..errors import UserError
from ..evaluation.scoring import evaluate, format_table
from ..io_utils import atomic_write_json
from ..motion.bvh import read_bvh
from ..motion.motion import Motion
from ..motion.resample import resample


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model_dir", metavar="DIR", help="model folder with manifest.json and model.onnx")
    p.add_argument("input", metavar="INPUT.bvh", help="the clip the model was trained on")
    p.add_argument("--n", type=int, default=5, help="samples per length")
    p.add_argument("--steps", type=int, default=50, help="sampling steps")
    p.add_argument("--seed", type=int, default=0, help="sampling and re-cut seed")
    p.add_argument("--baselines", action="store_true", help="also score the copy and re-cut baselines")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    p.add_argument("--no-foot-lock", action="store_true", help="do not score the samples with their feet locked as well")


def run(args: argparse.Namespace) -> int:
    from ..learn.manifest import load_model_dir

    if args.n < 1:
        raise UserError(f"--n must be at least 1, got {args.n}")
    if args.steps < 1:
        raise UserError(f"--steps must be at least 1, got {args.steps}")
    manifest, _ = load_model_dir(args.model_dir)
    if not os.path.isfile(args.input):
        raise UserError(f"{args.input}: no such file")
    motion = read_bvh(args.input)
    model_skel = manifest["skeleton"]
    if len(model_skel["names"]) != motion.skeleton.num_joints:
        raise UserError(f"{args.input}: has {motion.skeleton.num_joints} joints, the model in {args.model_dir} "
                        f"was trained on a skeleton with {len(model_skel['names'])}")
    frame_time = float(manifest["frame_time"])
    if abs(motion.frame_time - frame_time) > 1e-3 * frame_time:
        motion = resample(motion, 1.0 / frame_time)

    made: dict[tuple[int, int], list[Motion]] = {}

    def generate(n: int, frames: int) -> list[Motion]:
        from ..learn.sample import generate as sample_generate

        if (n, frames) not in made:
            made[n, frames] = sample_generate(args.model_dir, n, frames=frames, steps=args.steps, seed=args.seed, progress=True)
        return made[n, frames]

    rows = evaluate(motion, generate, args.n, seed=args.seed, baselines=args.baselines)
    if not args.no_foot_lock:
        from ..learn.footlock_samples import lock_samples

        said = []

        def locked(n: int, frames: int) -> list[Motion]:
            out, line = lock_samples(generate(n, frames), motion, int(manifest["features"]["up_axis"]))
            said.append(line)
            return out

        rows += [{**r, "name": "model, feet locked"} for r in evaluate(motion, locked, args.n, seed=args.seed)]
        print(said[0])
    result = {
        "model": os.fspath(args.model_dir),
        "input": os.fspath(args.input),
        "fps": 1.0 / frame_time,
        "input_frames": motion.num_frames,
        "n": args.n,
        "steps": args.steps,
        "seed": args.seed,
        "rows": rows,
    }
    print(format_table(rows))
    print(json.dumps(result, indent=1))
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0

"""The eval command: sample a model and score the samples against its training clip.

    python -m trainer eval DIR INPUT.bvh [--n 5] [--steps 50] [--seed 0] [--baselines] [--json PATH]

DIR is an exported model folder (manifest.json + model.onnx). The input clip is resampled to the
model's frame rate (manifest frame_time), as the trainer did, and n samples are generated at 1x
and at 2x its length (trainer.sample.generate) and scored with trainer.metrics.score. With
--baselines the copy and re-cut baselines (trainer.baselines) are scored in the same table.
"""
from __future__ import annotations

import argparse
import json
import os
from typing import Callable

from tqdm import tqdm

from .baselines import copy_baseline, recut_baseline
from .bvh import read_bvh
from .errors import UserError
from .io_utils import atomic_write_json
from .metrics import score
from .motion import Motion
from .resample import resample

# (key, column title, format) in table order
COLUMNS = [
    ("coverage", "cov", "{:.3f}"),
    ("global_diversity", "gdiv", "{:.4f}"),
    ("local_diversity", "ldiv", "{:.4f}"),
    ("jitter_ratio", "jitter", "{:.2f}"),
    ("skate_ratio", "skate", "{:.2f}"),
    ("reproduction_score", "repro", "{:.3f}"),
    ("diversity_score", "div", "{:.3f}"),
    ("harmonic_mean", "HM", "{:.3f}"),
]

Generator = Callable[[int, int], list[Motion]]  # (n, frames) -> n motions


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model_dir", metavar="DIR", help="model folder with manifest.json and model.onnx")
    p.add_argument("input", metavar="INPUT.bvh", help="the clip the model was trained on")
    p.add_argument("--n", type=int, default=5, help="samples per length (default 5)")
    p.add_argument("--steps", type=int, default=50, help="sampling steps (default 50)")
    p.add_argument("--seed", type=int, default=0, help="sampling and re-cut seed (default 0)")
    p.add_argument("--baselines", action="store_true", help="also score the copy and re-cut baselines")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")


def evaluate(motion: Motion, generate: Generator | None, n: int, seed: int = 0, baselines: bool = False,
             factors: tuple[int, ...] = (1, 2), progress: bool = True) -> list[dict]:
    """Score rows: {"name", "length" ("1x"...), "frames", metric: value ...}.

    motion: the input at the model's frame rate. generate(n, frames) gives the model's samples
    (None: baselines only). Baselines: copy at 1x (a copy has the input's length), re-cut at
    every factor."""
    jobs: list[tuple[str, int, Callable[[], list[Motion]]]] = []
    F = motion.num_frames
    for f in factors:
        if generate is not None:
            jobs.append(("model", f, lambda f=f: generate(n, f * F)))
    if baselines:
        jobs.append(("copy", 1, lambda: copy_baseline(motion, n)))
        for f in factors:
            jobs.append(("recut", f, lambda f=f: recut_baseline(motion, n, seed=seed, frames=f * F)))
    rows = []
    bar = tqdm(jobs, desc="eval", unit="set", disable=not progress)
    for name, f, make in bar:
        bar.set_postfix_str(f"{name} {f}x")
        samples = make()
        rows.append({"name": name, "length": f"{f}x", "frames": samples[0].num_frames, **score(motion, samples)})
    return rows


def format_table(rows: list[dict]) -> str:
    """The rows as a fixed-width text table, one line per row."""
    head = ["what", "len", "frames"] + [title for _, title, _ in COLUMNS]
    body = [[r["name"], r["length"], str(r["frames"])] + [fmt.format(r[k]) for k, _, fmt in COLUMNS] for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    line = lambda cells: "  ".join(c.rjust(w) if i >= 2 else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(b) for b in body])


def run(args: argparse.Namespace) -> int:
    from .manifest import load_model_dir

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

    def generate(n: int, frames: int) -> list[Motion]:
        from .sample import generate as sample_generate

        return sample_generate(args.model_dir, n, frames=frames, steps=args.steps, seed=args.seed, progress=True)

    rows = evaluate(motion, generate, args.n, seed=args.seed, baselines=args.baselines)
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

"""Training steps per second of this checkout against an earlier commit, on every clip of the broad set.

    .venv/bin/python scripts/bench_train_step.py --base COMMIT [--rounds 5] [--steps 30] [--out docs/benchmarks.md]

Why (issue 14, "make a step cheaper"): on this 2-core machine the 10-minute budget stops before
some models have learnt their clip, so every step saved is quality. The base commit's `trainer`
package is unpacked (`git archive`) into a temporary folder under another package name and both
Trainers are built in ONE process, for the same clip and the default TrainConfig (1 torch thread);
they then take turns of `--steps` steps, `--rounds` times, so that the machine's changing load
(other work on the shared cores) falls on both alike. Reported: the median steps/s of each, and
the loss both reach after the same steps (the same seed and crops: the change must not change what
is learnt beyond float rounding). Writes the "## A cheaper training step" section of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from trainer.evaluation.bench import _machine, write_section  # noqa: E402
from trainer.evaluation.corpus import CORPUS, broad_set  # noqa: E402

SECTION = "## A cheaper training step"


def unpack_base(commit: str, into: Path) -> str:
    """The base commit's trainer/ as package `base_trainer` (and its shared/ beside it); returns its name."""
    pkg = into / "base_trainer"
    data = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "trainer", "shared"], check=True,
                          capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=data, check=True)
    (into / "trainer").rename(pkg)
    sys.path.insert(0, str(into))
    return "base_trainer"


def trainer_for(pkg: str, clip_path: str):
    """A Trainer of package `pkg` (trainer or base_trainer) with the default config, 1 thread."""
    cfg_mod = importlib.import_module(f"{pkg}.learn.config")
    clip_mod = importlib.import_module(f"{pkg}.learn.clip")
    train_mod = importlib.import_module(f"{pkg}.learn.train")
    cfg = dataclasses.replace(cfg_mod.TrainConfig(), threads=1, max_steps=10**9, seed=0)
    return train_mod.Trainer(cfg, clip_mod.load_clip(clip_path, cfg), "cpu")


def race(trainers: dict, rounds: int, steps: int) -> dict:
    """{name: (median steps/s, last loss)} with the trainers taking turns of `steps` steps."""
    rates = {k: [] for k in trainers}
    loss = {}
    for tr in trainers.values():
        for _ in range(3):  # warm-up
            tr.step(0.0)
    for _ in range(rounds):
        for k, tr in trainers.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                loss[k] = tr.step(0.5)
            rates[k].append(steps / (time.perf_counter() - t0))
    return {k: (statistics.median(rates[k]), loss[k]) for k in trainers}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--base", required=True, help="the commit to compare with")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=30, help="steps per turn")
    p.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    a = p.parse_args()
    os.chdir(ROOT)  # the corpus path is relative to the repository
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "trainer/learn/model.py", "trainer/learn/train.py"], capture_output=True, text=True).stdout.strip()
    base = subprocess.run(["git", "rev-parse", "--short", a.base], capture_output=True, text=True, check=True).stdout.strip()
    rows = []
    t_start, machine = time.time(), _machine()
    with tempfile.TemporaryDirectory() as tmp:
        base_pkg = unpack_base(a.base, Path(tmp))
        for clip in broad_set():
            trs = {"base": trainer_for(base_pkg, clip), "this": trainer_for("trainer", clip)}
            C, F = trs["this"].clip.z.shape
            r = race(trs, a.rounds, a.steps)
            rows.append((Path(clip).relative_to(CORPUS), C, trs["this"].L, trs["this"].cfg.kernel, r))
            print(f"{rows[-1][0]}: {r['base'][0]:.1f} -> {r['this'][0]:.1f} steps/s", flush=True)
    speedups = [r["this"][0] / r["base"][0] for *_, r in rows]
    lines = [
        f"Measured by `.venv/bin/python scripts/bench_train_step.py --base {base}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(t_start))}: "
        f"{machine}, {(time.time() - t_start) / 60:.0f} minutes. "
        f"This checkout ({head}{' with uncommitted changes' if dirty else ''}) against {base}, both Trainers in one "
        f"process with the default TrainConfig and 1 torch thread, taking turns of {a.steps} steps {a.rounds} times "
        "after 3 warm-up steps (so the shared machine's load falls on both alike); median steps/s.",
        "",
        "What changed: the per-frame LayerNorm and pointwise MLP run as torch's fused `layer_norm` and one "
        "matrix product over all B x T frames on (B, T, W) instead of written-out ops and B small products on "
        "(B, W, T) (the ONNX export still traces the written-out ops, trainer/learn/model.py); AdamW is `fused`, "
        "the EMA one `_foreach_lerp_` and gradient clipping `foreach` instead of Python loops over the parameters.",
        "",
        "| clip | channels | crop frames | kernel | base steps/s | this steps/s | speed-up | loss after the same steps, base / this |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, C, L, k, r in rows:
        lines.append(f"| {name} | {C} | {L} | {k} | {r['base'][0]:.1f} | {r['this'][0]:.1f} | "
                     f"{r['this'][0] / r['base'][0]:.2f}x | {r['base'][1]:.5f} / {r['this'][1]:.5f} |")
    lines += ["", f"Speed-up over the {len(rows)} clips: median {statistics.median(speedups):.2f}x, "
                  f"range {min(speedups):.2f}x to {max(speedups):.2f}x. In a 10-minute budget that is the same factor "
                  "more steps (the training's last line reports steps and steps/s)."]
    write_section(Path(a.out), "\n".join(lines), SECTION)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

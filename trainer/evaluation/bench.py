"""The bench command: training and sampling speed, written into docs/benchmarks.md.

    python -m trainer bench [--seconds S] [--out docs/benchmarks.md]

- training: steps/s of the default TrainConfig on the default clip (the procedural spider of
  trainer.motion.demo_motion, 16 s at 30 fps), torch CPU, 1 and 2 threads, after 3 warm-up steps;
- sampling: ms per DDIM step (one net call plus the update) for 1 and 16 samples of 300 frames
  on onnxruntime CPU, with the default config's network exported for the spider's channels
  (speed does not depend on the weights), 1 and 2 intra-op threads.
Only the "## Python (trainer)" section of the file is replaced; other sections stay as they are.
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_text

ROOT = Path(__file__).resolve().parents[2]  # the repository
SECTION = "## Python (trainer)"


def cpu_model(default: str) -> str:
    """The CPU's model name from /proc/cpuinfo, or `default` where there is none."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return default


def _machine() -> str:
    import torch

    cpu = cpu_model(platform.processor() or platform.machine())
    gpu = "CUDA available" if torch.cuda.is_available() else "no GPU"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{os.cpu_count()} CPU cores ({cpu}), {gpu}, torch {torch.__version__}, 1-minute load average {load:.1f} at the start"


def bench_training(clip_path: str, seconds: float, threads: int) -> tuple[float, int, dict]:
    """(steps/s, steps timed, facts) of the default config."""
    import dataclasses

    from ..learn.config import TrainConfig
    from ..learn.model import count_parameters
    from ..learn.clip import load_clip
    from ..learn.train import Trainer

    cfg = dataclasses.replace(TrainConfig(), threads=threads, max_steps=10**9)
    clip = load_clip(clip_path, cfg)
    tr = Trainer(cfg, clip, "cpu")
    for _ in range(3):
        tr.step(0.0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or n < 5:
        tr.step(0.5)
        n += 1
    rate = n / (time.perf_counter() - t0)
    return rate, n, {"channels": clip.z.shape[0], "frames": clip.z.shape[1], "crop": tr.L,
                     "parameters": count_parameters(tr.net), "batch": cfg.batch, "config": tr.cfg}


def bench_sampling(onnx_bytes: bytes, channels: int, batch: int, threads: int, steps: int = 10) -> float:
    """ms per DDIM step for `batch` samples of 300 frames (after 2 warm-up calls)."""
    from ..learn.diffusion import Diffusion
    from ..learn.rng import batch_noise
    from ..learn.sample import OnnxNet

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.onnx"
        path.write_bytes(onnx_bytes)
        net = OnnxNet(path, threads=threads)
    x = batch_noise(0, 0, batch, channels, 300).astype(np.float32)
    for _ in range(2):
        net(x, np.full(batch, 500, np.float32))
    x_T = batch_noise(1, 0, batch, channels, 300)
    t0 = time.perf_counter()
    Diffusion().ddim_sample(net, lambda k: x_T, steps=steps)
    return (time.perf_counter() - t0) / steps * 1000


def write_section(path: Path, body: str, section: str = SECTION) -> None:
    """Replace (or append) the `section` of the markdown file at `path`, atomically."""
    text = path.read_text() if path.is_file() else "# Benchmarks\n"
    block = f"{section}\n\n{body.strip()}\n"
    pattern = re.compile(rf"^{re.escape(section)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: block + "\n", text).rstrip() + "\n"
    else:
        text = text.rstrip() + "\n\n" + block
    atomic_write_text(path, text)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seconds", type=float, default=20.0, help="seconds of training to time per setting")
    p.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"), help="markdown file to update (default: docs/benchmarks.md)")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..motion.bvh import save_bvh
    from ..motion.demo_motion import make_spider
    from ..learn.export import export_onnx
    from ..learn.model import Denoiser

    rows_train, rows_sample = [], []
    with tempfile.TemporaryDirectory() as tmp:
        clip = os.path.join(tmp, "spider.bvh")
        save_bvh(make_spider(), clip)
        jobs = [("train", th) for th in (1, 2)] + [("sample", (b, th)) for b in (1, 16) for th in (1, 2)]
        facts, onnx_bytes = None, None
        for kind, arg in tqdm(jobs, desc="bench", unit="run"):
            if kind == "train":
                rate, n, facts = bench_training(clip, args.seconds, arg)
                rows_train.append(f"| {arg} | {rate:.2f} | {n} |")
            else:
                if onnx_bytes is None:
                    cfg = facts["config"]
                    onnx_bytes, _ = export_onnx(Denoiser(facts["channels"], cfg), facts["channels"], cfg)
                b, th = arg
                ms = bench_sampling(onnx_bytes, facts["channels"], b, th)
                rows_sample.append(f"| {b} | {th} | {ms:.1f} | {ms * 50 / 1000:.2f} |")
    cfg = facts["config"]
    body = f"""
Measured by `python -m trainer bench` on {time.strftime('%Y-%m-%d', time.gmtime())}: {_machine()}.
The 2 cores are shared with other work on this machine, so the numbers vary from run to run
(two torch threads can be much slower than one when another process is busy).

Training: the default TrainConfig (depth {cfg.depth}, width {cfg.width}, kernel {cfg.kernel} and drop path {cfg.drop_path:g} (both auto for this clip), batch
{facts['batch']} crops of {facts['crop']} frames, {facts['parameters']:,} parameters) on the procedural
spider (`trainer.motion.demo_motion`, {facts['frames']} frames at 30 fps, {facts['channels']} feature channels),
timed for {args.seconds:g} s after 3 warm-up steps.

| torch threads | steps/s | steps timed |
|---|---|---|
{chr(10).join(rows_train)}

Sampling: the same network exported to ONNX, onnxruntime {_ort_version()} CPU, 300 frames, one
DDIM step = one net call + the update (10 steps timed after 2 warm-up calls).

| samples | ORT threads | ms per step | s for 50 steps |
|---|---|---|---|
{chr(10).join(rows_sample)}
"""
    write_section(Path(args.out), body)
    print(body.strip())
    print(f"updated {args.out}")
    return 0


def _ort_version() -> str:
    import onnxruntime

    return onnxruntime.__version__

"""The evaluate command: train the default config on several clips, score it, the baselines and
the thesis' ablation, and write docs/evaluation.md (issue 6).

    python -m trainer evaluate [--clips FILE...] [--minutes M] [--out docs] [--ablation]
                               [--ablation-minutes m] [--quick] [--workers N] [--time-limit MIN]

For every clip: train TrainConfig() for M minutes (in-process, trainer.train.Trainer), generate
5 samples at 1x and at 2x the clip's length (50 DDIM steps, seed 0) and score them with
trainer.metrics.score against the clip at the training frame rate; score the copy and re-cut
baselines (trainer.baselines) the same way. --ablation adds, at m minutes per model: cosine vs
linear schedule, 6D vs quaternion vs Euler, half / double depth, half / double receptive field
(rf_scale: the kernel follows it), and 50 / 100 / 1000 sampling steps on the main models,
all scored at 1x.

Everything is cached under runs/evaluate/ (--cache): one folder per trained model, named by a
hash of the clip's path and bytes and the config dict (budget included), holding the model
folder, checkpoint.pt, losses.json and one score file per sampling setting (whose key adds the
sample count, lengths, seed and the source of trainer/metrics.py). A rerun retrains nothing it
has and resumes a model whose training stopped from its checkpoint. Each job is locked
(fcntl.flock) while it runs, so --workers N (or N copies of the command) share the work.
"""
from __future__ import annotations

import argparse
import dataclasses
import fcntl
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .config import TrainConfig
from .errors import UserError
from .io_utils import atomic_write_json

DEFAULT_CLIPS = [
    "../shared/bvh/ganimator/Crab-dance-long.bvh",
    "../shared/bvh/Anytop/Chicken_IdlePecking.bvh",
    "../shared/bvh/ganimator/normal.bvh",
    "../shared/bvh/Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh",
]
QUICK = {"width": 32, "depth": 2, "time_dim": 32, "batch": 16}  # --quick's small network
RUN_FIELDS = ("device", "threads", "checkpoint_minutes")  # change how, not what, is trained: not in the key

# The ablation: (name, what it tests, TrainConfig overrides as a function of the base config).
ABLATION: list[tuple[str, str, Callable[[TrainConfig], dict]]] = [
    ("default", "the default config at the ablation budget", lambda c: {}),
    ("linear schedule", "schedule", lambda c: {"schedule": "linear"}),
    ("quaternion", "rotation features", lambda c: {"representation": "quaternion"}),
    ("euler", "rotation features", lambda c: {"representation": "euler"}),
    ("half depth", "depth", lambda c: {"depth": max(1, c.depth // 2)}),
    ("double depth", "depth", lambda c: {"depth": 2 * c.depth}),
    ("half receptive field", "receptive field", lambda c: {"rf_scale": c.rf_scale / 2}),
    ("double receptive field", "receptive field", lambda c: {"rf_scale": 2 * c.rf_scale}),
]
ABLATION_STEPS = (100, 1000)  # sampling steps scored on the main models besides the default 50


class Busy(Exception):
    """Another process holds the lock this job needs; try it again later."""


@dataclass
class Settings:
    """What every job shares: the cache folder, n samples per length at `factors` x the clip's
    length, the sampling seed and default DDIM steps, threads per process, progress output, and
    the time (time.time()) after which no training starts."""

    cache: Path
    n: int = 5
    factors: tuple[int, ...] = (1, 2)
    seed: int = 0
    steps: int = 50
    threads: int = 0
    progress: bool = True
    deadline: float = float("inf")


@dataclass
class Job:
    """Train (or find) one model and score it with `steps` sampling steps; kind "baselines"
    scores the copy and re-cut baselines of the clip instead."""

    group: str  # "main" | "ablation" | "steps" | "baselines"
    clip: str
    config: str = "default"
    overrides: dict = field(default_factory=dict)
    minutes: float = 0.0
    steps: int = 50
    base: dict = field(default_factory=dict)  # the config the overrides apply to (TrainConfig fields)
    factors: tuple[int, ...] | None = None  # sample lengths in clip lengths (None: Settings.factors)

    def train_config(self) -> TrainConfig:
        cfg = dataclasses.replace(TrainConfig.from_json(self.base), **self.overrides)
        cfg.minutes = float(self.minutes)
        return cfg


# --------------------------------------------------------------------------- cache keys and locks
def file_sha256(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def model_key(clip: str, cfg: TrainConfig) -> str:
    """Hash of the clip's path and bytes and the config dict (minutes included, run-only fields not)."""
    c = {k: v for k, v in cfg.to_json().items() if k not in RUN_FIELDS}
    return _hash({"clip": os.path.normpath(clip), "sha256": file_sha256(clip), "config": c})


def score_key(s: Settings, steps: int | None, factors: tuple[int, ...]) -> str:
    """Hash of what a score depends on besides the model: samples, lengths, seed, steps, metric code."""
    src = "".join(Path(__file__).with_name(f).read_text() for f in ("metrics.py", "baselines.py", "smoothing.py"))
    return _hash({"n": s.n, "factors": list(factors), "seed": s.seed, "steps": steps, "smoothing": "manifest",
                  "code": hashlib.sha256(src.encode()).hexdigest()})


def job_dir(s: Settings, job: Job) -> Path:
    stem = Path(job.clip).stem
    if job.group == "baselines":  # they depend on the clip and its training frame rate only
        clip = {"clip": os.path.normpath(job.clip), "sha256": file_sha256(job.clip), "fps": job.train_config().fps}
        return s.cache / f"baselines-{stem}-{_hash(clip)}"
    return s.cache / f"{stem}-{model_key(job.clip, job.train_config())}"


class Lock:
    """An exclusive, non-blocking fcntl lock on `path`; `with Lock(p) as ok:` ok is False when
    another process holds it. Released when the block ends (or the process dies)."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(self.path, "a")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False

    def __exit__(self, *exc) -> None:
        self.fh.close()  # closing the descriptor releases the lock


# --------------------------------------------------------------------------- training
def log_losses(trainer, path: Path, every: int = 10) -> list:
    """Record the loss of `trainer` while Trainer.fit runs: every `every` steps one row
    [step, seconds of training, mean loss of those steps], written to `path` (JSON) whenever the
    trainer writes its checkpoint, so a resumed run continues the same log. Returns the live list."""
    rows = json.loads(path.read_text()) if path.is_file() else []
    rows[:] = [r for r in rows if r[0] <= trainer.step_count]
    recent: list[float] = []
    step, save = trainer.step, trainer.save_checkpoint

    def logged_step(progress: float) -> float:
        loss = step(progress)
        recent.append(loss)
        if len(recent) == every:
            rows.append([trainer.step_count, round(trainer.elapsed, 2), float(f"{np.mean(recent):.6g}")])
            recent.clear()
        return loss

    def logged_save(p) -> None:
        save(p)
        atomic_write_json(path, rows, indent=None)

    trainer.step, trainer.save_checkpoint = logged_step, logged_save
    return rows


def train_model(clip: str, cfg: TrainConfig, folder: Path, progress: bool = True) -> dict:
    """Train cfg on the clip into folder/model (resuming from folder/model/checkpoint.pt when it is
    there) and write folder/train.json: steps, seconds, final loss, parameters, receptive field."""
    import torch

    from .model import count_parameters, receptive_field
    from .train import CHECKPOINT, Trainer, load_clip, pick_device, write_model_dir

    cfg.validate()
    model = folder / "model"
    model.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, load_clip(clip, cfg), pick_device(cfg.device))  # trainer.cfg: kernel resolved
    ckpt = model / CHECKPOINT
    if ckpt.is_file():
        trainer.load_state_dict(torch.load(ckpt, map_location="cpu", weights_only=False))
    log_losses(trainer, folder / "losses.json")
    trainer.fit(ckpt, progress=progress)
    trainer.save_checkpoint(ckpt)
    write_model_dir(model, trainer)
    info = {"steps": trainer.step_count, "seconds": round(trainer.elapsed, 2), "final_loss": trainer.last_loss,
            "parameters": count_parameters(trainer.net), "receptive_field": receptive_field(trainer.cfg),
            "crop_frames": trainer.L, "threads": torch.get_num_threads(), "config": trainer.cfg.to_json()}
    atomic_write_json(folder / "train.json", info)
    return info


def input_motion(clip: str, fps: float):
    """The clip as the trainer sees it: read and resampled down to `fps` when it is faster."""
    from .train import load_clip

    return load_clip(clip, TrainConfig(fps=fps), 2).motion


def sampler(model: Path, steps: int, seed: int, threads: int, progress: bool):
    """generate(n, frames) -> n Motions from the model folder (trainer.sample, onnxruntime)."""
    from .manifest import load_model_dir
    from .sample import OnnxNet, sample_features, to_motion
    from .smoothing import smooth_time

    manifest, onnx_path = load_model_dir(model)
    net = OnnxNet(onnx_path, threads)
    sigma = float(manifest.get("sampling", {}).get("smoothing", 0.0))  # as the app and `sample` apply it

    def generate(n: int, frames: int):
        z = smooth_time(sample_features(manifest, net, n, frames, steps, seed, progress=progress), sigma)
        return [to_motion(manifest, z[b]) for b in range(n)]

    return generate


# --------------------------------------------------------------------------- one job
def run_job(s: Settings, job: Job) -> dict:
    """The job's result (from the cache when it is there): {"job", "rows", "train", "losses"}.
    Raises Busy when another process holds the model this job needs."""
    from .cmd_eval import evaluate

    folder = job_dir(s, job)
    steps = None if job.group == "baselines" else job.steps
    factors = tuple(job.factors or s.factors)
    out = folder / f"scores-{steps or 'baselines'}-{score_key(s, steps, factors)}.json"
    if out.is_file():
        return json.loads(out.read_text())
    cfg = job.train_config()
    motion = input_motion(job.clip, cfg.fps)
    result = {"job": dataclasses.asdict(job)}
    if job.group == "baselines":
        result["rows"] = evaluate(motion, None, s.n, seed=s.seed, baselines=True, factors=factors,
                                  progress=s.progress)
    else:
        if not (folder / "train.json").is_file():
            with Lock(folder / "train.lock") as ok:
                if not ok:
                    raise Busy(str(folder))
                if not (folder / "train.json").is_file():
                    if time.time() > s.deadline:
                        raise TimeoutError("--time-limit passed before this model was trained")
                    atomic_write_json(folder / "job.json", {"clip": job.clip, "sha256": file_sha256(job.clip),
                                                            "config": cfg.to_json()})
                    cfg.threads = s.threads
                    train_model(job.clip, cfg, folder, s.progress)
        gen = sampler(folder / "model", job.steps, s.seed, s.threads, s.progress)
        result["rows"] = [dict(r, steps=job.steps) for r in
                          evaluate(motion, gen, s.n, seed=s.seed, factors=factors, progress=s.progress)]
        result["train"] = json.loads((folder / "train.json").read_text())
        losses = folder / "losses.json"
        result["losses"] = thin(json.loads(losses.read_text())) if losses.is_file() else []
    result["folder"] = str(folder)
    atomic_write_json(out, result)
    return result


def thin(rows: list, most: int = 100) -> list:
    """At most `most` rows of a loss log, evenly spaced (the last one kept)."""
    if len(rows) <= most:
        return rows
    idx = np.unique(np.linspace(0, len(rows) - 1, most).round().astype(int))
    return [rows[i] for i in idx]


def run_jobs(s: Settings, jobs: list[Job], poll: float = 5.0) -> tuple[list[dict], list[dict]]:
    """Run every job once, in order, skipping those another process holds and coming back to
    them (every `poll` seconds) until they are done. Returns (results, failures) in job order."""
    done: dict[int, dict] = {}
    failed: dict[int, dict] = {}
    pending = list(range(len(jobs)))
    while pending:
        waiting = []
        for i in pending:
            job = jobs[i]
            folder = job_dir(s, job)
            with Lock(folder / f"job-{job.steps if job.group != 'baselines' else 'baselines'}.lock") as ok:
                if not ok:
                    waiting.append(i)
                    continue
                if s.progress:
                    print(f"[{len(done) + len(failed) + 1}/{len(jobs)}] {job.group}: {Path(job.clip).name}, "
                          f"{job.config}" + ("" if job.group == "baselines" else
                                             f", {job.minutes:g} min, {job.steps} steps"), flush=True)
                try:
                    done[i] = run_job(s, job)
                except Busy:
                    waiting.append(i)
                except Exception as e:  # one bad clip must not stop the others; the document lists it
                    failed[i] = {"job": dataclasses.asdict(job), "error": f"{type(e).__name__}: {e}"}
                    print(f"failed: {failed[i]['error']}", file=sys.stderr, flush=True)
                    if not isinstance(e, (UserError, TimeoutError)):
                        traceback.print_exc()
        if waiting and len(waiting) == len(pending):
            time.sleep(poll)
        pending = waiting
    return [done[i] for i in sorted(done)], [failed[i] for i in sorted(failed)]


# --------------------------------------------------------------------------- the plan
def plan(clips: list[str], base: TrainConfig, minutes: float, ablation_minutes: float | None,
         steps: int = 50) -> list[Job]:
    """Baselines and main models first, then the step counts on the main models, then the
    ablation one config at a time over all clips (so a run stopped by --time-limit has whole
    rows); the step counts and the ablation are scored at 1x only."""
    b = base.to_json()
    jobs = [Job("baselines", c, config="copy / re-cut", base=b) for c in clips]
    jobs += [Job("main", c, minutes=minutes, steps=steps, base=b) for c in clips]
    if ablation_minutes is not None:
        jobs += [Job("steps", c, minutes=minutes, steps=k, base=b, factors=(1,)) for k in ABLATION_STEPS for c in clips]
        for name, _, overrides in ABLATION:
            jobs += [Job("ablation", c, name, overrides(base), ablation_minutes, steps, b, (1,)) for c in clips]
    return jobs


def machine() -> dict:
    """The machine the numbers came from: CPU model and count, load, library versions."""
    import onnxruntime
    import torch

    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
            "load_average": [round(x, 2) for x in os.getloadavg()], "python": platform.python_version(),
            "torch": torch.__version__, "onnxruntime": onnxruntime.__version__, "platform": platform.platform()}


# --------------------------------------------------------------------------- command
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--clips", nargs="+", metavar="FILE", help="BVH clips (default: the four of issue 3, in ../shared/bvh)")
    p.add_argument("--minutes", type=float, help="training budget per main model (default 10; --quick 0.2)")
    p.add_argument("--ablation", action="store_true", help="also run the ablation")
    p.add_argument("--ablation-minutes", type=float, help="training budget per ablation model (default minutes / 5)")
    p.add_argument("--quick", action="store_true", help="1 clip, 2 samples, a small network (to try the command)")
    p.add_argument("--out", help="folder for evaluation.md and evaluation/ (default docs; --quick runs/evaluate/quick)")
    p.add_argument("--cache", default="runs/evaluate", help="cache folder (default runs/evaluate)")
    p.add_argument("--workers", type=int, default=1, help="processes sharing the jobs (default 1)")
    p.add_argument("--threads", type=int, default=0, help="torch/onnxruntime threads per worker (default: cores / workers)")
    p.add_argument("--time-limit", type=float, help="start no training after this many minutes; the document lists what was left")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # a helper process of --workers


def command_line(a: argparse.Namespace) -> list[str]:
    """The options of this run, spelt out (what the document quotes and --workers' helpers get)."""
    out = ["--clips", *a.clips, "--minutes", f"{a.minutes:g}"]
    if a.ablation:
        out += ["--ablation", "--ablation-minutes", f"{a.ablation_minutes:g}"]
    if a.quick:
        out.append("--quick")
    out += ["--cache", a.cache]
    if a.workers > 1:
        out += ["--workers", str(a.workers)]
    if a.threads:
        out += ["--threads", str(a.threads)]
    if a.time_limit is not None:
        out += ["--time-limit", f"{a.time_limit:g}"]
    return out


def run(args: argparse.Namespace) -> int:
    started = time.time()
    args.clips = args.clips or (DEFAULT_CLIPS[1:2] if args.quick else DEFAULT_CLIPS)
    args.minutes = args.minutes if args.minutes is not None else (0.2 if args.quick else 10.0)
    if args.ablation and args.ablation_minutes is None:
        args.ablation_minutes = args.minutes / 5
    if args.minutes <= 0 or (args.ablation and args.ablation_minutes <= 0) or args.workers < 1:
        raise UserError("--minutes and --ablation-minutes must be above 0, --workers at least 1")
    for c in args.clips:
        if not os.path.isfile(c):
            raise UserError(f"{c}: no such file")
    base = TrainConfig(**QUICK) if args.quick else TrainConfig()
    s = Settings(cache=Path(args.cache), n=2 if args.quick else 5,
                 threads=args.threads or max(1, (os.cpu_count() or 1) // args.workers))
    if args.time_limit is not None:
        s.deadline = started + 60 * args.time_limit
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(s.threads)
    try:
        return _run(args, s, base, started)
    finally:
        torch.set_num_threads(threads)


def _run(args: argparse.Namespace, s: Settings, base: TrainConfig, started: float) -> int:
    info = machine()  # the load average before this run adds to it
    jobs = plan(args.clips, base, args.minutes, args.ablation_minutes if args.ablation else None, s.steps)
    helpers = []
    if not args.worker:
        opts = command_line(args)
        if not args.threads:
            opts += ["--threads", str(s.threads)]
        helpers = [subprocess.Popen([sys.executable, "-m", "trainer", "evaluate", *opts, "--worker"])
                   for _ in range(args.workers - 1)]
    try:
        results, failures = run_jobs(s, jobs)  # waits for the jobs a helper holds, then reads its results
        for h in helpers:
            h.wait()
    finally:
        for h in helpers:  # stopped early (Ctrl-C, an error): stop the helpers too
            if h.poll() is None:
                h.terminate()
    if args.worker:
        return 0
    out = Path(args.out or ("runs/evaluate/quick" if args.quick else "docs"))
    report = {"command": "python -m trainer evaluate " + " ".join(command_line(args)),
              "machine": dict(info, load_average_end=[round(x, 2) for x in os.getloadavg()]), "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(started)),
              "wall_minutes": round((time.time() - started) / 60, 1),
              "settings": {"clips": args.clips, "minutes": args.minutes, "ablation_minutes": args.ablation_minutes,
                           "n": s.n, "factors": list(s.factors), "seed": s.seed, "steps": s.steps,
                           "workers": args.workers, "threads": s.threads, "base_config": base.to_json(),
                           "ablation": [[n, what, o(base)] for n, what, o in ABLATION] if args.ablation else [],
                           "ablation_steps": list(ABLATION_STEPS) if args.ablation else []},
              "results": results, "failures": failures}
    write_document(report, out, s)
    print(f"wrote {out / 'evaluation.md'} ({len(results)} results, {len(failures)} failed) in "
          f"{(time.time() - started) / 60:.1f} min")
    return 0 if not failures else 1


# --------------------------------------------------------------------------- the document
METRICS_TEXT = """\
All metrics come from `trainer/metrics.py` (`score(input, samples)`). Every motion is resampled to
30 fps, turned into FK joint and End Site positions and divided by the skeleton's rest size (the
diagonal of the rest pose's bounding box), so no number depends on the file's units or frame
rate. A *window* is a run of w frames moved on the ground so that its first frame's root is at
the origin facing forward; the distance of two windows (or poses) is the RMS joint distance in
rest sizes.

- **coverage** (cov, higher = more of the input reproduced): the share of the input's 30-frame
  windows whose nearest generated 30-frame window (over all samples) is closer than 0.05 rest
  sizes. 1 means every part of the input shows up somewhere in the samples.
- **global diversity** (gdiv, higher = less copying of long pieces): GANimator's patched nearest
  neighbour: the cheapest cut of each sample into segments of at least 30 frames, each matched
  to a contiguous piece of the input, as cost (pose distance) per frame; mean over samples.
  0 = the sample is the input re-cut into pieces of 1 s or longer.
- **local diversity** (ldiv): the mean, over every generated 15-frame window, of the distance to
  its nearest input 15-frame window. 0 = every half second is copied from the input.
- **jitter ratio** (jitter, 1 = as smooth as the input): mean norm of the second difference of
  the joint positions of the samples over that of the input.
- **reproduction score** (repro, SinMDM, higher = closer statistics): 1 - SiFID / SiFID_ref,
  clipped to [0, 1], where SiFID is the Fréchet distance between Gaussians fitted to the input's
  and a sample's 24-frame windows (the raw windows: there is no learned motion embedding for an
  arbitrary skeleton) and SiFID_ref = tr(covariance of the input's windows), the distance of a
  generator frozen at the input's mean window.
- **diversity score** (div, SinMDM): the harmonic mean of inter diversity (distance between
  different samples at the same times, over the input's own window-to-window distance) and
  1 - |intra diversity of a sample - intra diversity of the input| / that of the input, each
  clipped to [0, 1].
- **harmonic mean** (HM, SinMDM): 3 / (1 / repro + 2 / div), the thesis' single number for the
  reproduction / diversity trade-off.
"""

THESIS = {"reproduction_score": 89.3, "diversity_score": 1.07, "harmonic_mean": 2.11}


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"] + \
        ["| " + " | ".join(r) + " |" for r in body]


def _cells(row: dict) -> list[str]:
    from .cmd_eval import COLUMNS

    return [fmt.format(row[k]) for k, _, fmt in COLUMNS]


def _mean(rows: list[dict]) -> dict:
    from .cmd_eval import COLUMNS

    return {k: float(np.mean([r[k] for r in rows])) for k, _, _ in COLUMNS}


def _head() -> list[str]:
    from .cmd_eval import COLUMNS

    return [title for _, title, _ in COLUMNS]


def _rows(results: list[dict], group: str, config: str | None = None, steps: int | None = None) -> list[tuple[dict, dict]]:
    """(result, score row) pairs of a group, optionally one config / step count."""
    out = []
    for r in results:
        j = r["job"]
        if j["group"] == group and (config is None or j["config"] == config) and (steps is None or j["steps"] == steps):
            out += [(r, row) for row in r["rows"]]
    return out


def _clip(r: dict) -> str:
    return Path(r["job"]["clip"]).stem


def _per_length_means(pairs: list[tuple[dict, dict]], name: str | None = None) -> dict[str, dict]:
    lengths: dict[str, list[dict]] = {}
    for _, row in pairs:
        if name is None or row["name"] == name:
            lengths.setdefault(row["length"], []).append(row)
    return {k: _mean(v) for k, v in lengths.items()}


def write_document(report: dict, out: Path, s: Settings) -> None:
    """out/evaluation.md, out/evaluation/results.json and out/evaluation/*.png from the results."""
    figs = out / "evaluation"
    figs.mkdir(parents=True, exist_ok=True)
    atomic_write_json(figs / "results.json", report)
    res, st = report["results"], report["settings"]
    m = report["machine"]
    L = ["# Evaluation", "",
         f"Written by `{report['command']}` (started {report['started']}, {report['wall_minutes']} minutes "
         "wall time; results cached by an earlier run of the same settings are reused); every number below comes "
         "from it, and `evaluation/results.json` holds them all. "
         f"Each model is trained on one clip with {_config_words(st)} ({st['minutes']:g} minutes of training per "
         f"main model" + (f", {st['ablation_minutes']:g} minutes per ablation model" if st["ablation_minutes"] else "")
         + f"), then {st['n']} samples at {' and '.join(f'{f}x' for f in st['factors'])} the clip's length are "
         f"generated with {st['steps']} DDIM steps (seed {st['seed']}) and scored against the clip at the training "
         "frame rate (30 fps; faster clips are resampled down to it, as the trainer does).", "",
         "## Machine", "",
         f"{m['cores']} CPU cores ({m['cpu']}), " + (f"GPU {m['gpu']}" if m["gpu"] else "no GPU") +
         f"; Python {m['python']}, torch {m['torch']}, onnxruntime {m['onnxruntime']}; {m['platform']}. "
         f"{st['workers']} worker process(es) with {st['threads']} torch thread(s) each. Load average (1, 5, 15 min) at the start "
         f"{', '.join(str(x) for x in m['load_average'])}, at the end {', '.join(str(x) for x in m['load_average_end'])}. Training budgets are wall-clock, so on a "
         "shared or slower machine a model gets fewer steps in the same minutes: the step counts are in the tables.",
         "", "## Metrics", "", METRICS_TEXT]

    # main table
    main = _rows(res, "main")
    L += [f"## Default config, {st['minutes']:g} minutes per clip", ""]
    body = []
    for r, row in main:
        t = r["train"]
        body.append([_clip(r), row["length"], str(row["frames"]), f"{t['steps']}", f"{t['final_loss']:.4f}"] + _cells(row))
    for length, mean in _per_length_means(main).items():
        body.append([f"**average**", length, "", "", ""] + _cells(mean))
    L += _table(["clip", "len", "frames", "train steps", "final loss"] + _head(), body) + [""]

    # baselines
    base = _rows(res, "baselines")
    L += ["## Baselines", "",
          f"`copy`: the input itself, {st['n']} times (coverage 1, no diversity: the upper bound of reproduction). "
          "`recut`: the input cut into random 1-3 second segments pasted end to end with the root trajectory "
          "continued across each cut (a motion graph without blending). Scored exactly like the model.", ""]
    body = [[_clip(r), row["name"], row["length"], str(row["frames"])] + _cells(row) for r, row in base]
    for name in ("copy", "recut"):
        for length, mean in _per_length_means(base, name).items():
            body.append(["**average**", name, length, ""] + _cells(mean))
    L += _table(["clip", "what", "len", "frames"] + _head(), body) + [""]
    L += _verdict(main, base)

    # the thesis' numbers
    L += ["## Against the thesis' numbers", ""]
    one = _per_length_means(main).get("1x")
    if one:
        ours = ", ".join(f"{k.replace('_', ' ')} {one[k]:.3f}" for k in THESIS)
        L += [f"The thesis reports reproduction 89.3, diversity 1.07 and harmonic mean 2.11. Our averages at 1x are "
              f"{ours}. They disagree, and are not comparable number for number: ours are each normalised to "
              "[0, 1] by references taken from the input clip itself (rest-size units, raw joint-position windows), "
              "while the thesis' come from a learned HumanML3D motion embedding and fixed norms of its own, which "
              f"depend on its skeleton and units. Our formula, HM = 3 / (1 / repro + 2 / div), would turn 89.3 and "
              f"1.07 into {3 / (1 / THESIS['reproduction_score'] + 2 / THESIS['diversity_score']):.2f}, not 2.11, so the "
              "thesis' three numbers are on other scales or combined otherwise. Compare our rows with each other and "
              "with the baselines, not with the thesis.", ""]

    if st["ablation_minutes"]:
        L += _ablation_section(res, st)
    L += _figures(res, st, figs, s)
    if report["failures"]:
        L += ["## Not run or failed", ""] + [
            f"- {f['job']['group']} / {Path(f['job']['clip']).name} / {f['job']['config']}: {f['error']}"
            for f in report["failures"]] + [""]
    L += ["## Reproduce", "", "```", report["command"], "```", "",
          "Results are cached under the cache folder (`runs/evaluate/` by default) per clip and config; running "
          "the same command again rescores nothing and retrains nothing that is there, and resumes an "
          "interrupted training from its checkpoint. Changing `trainer/metrics.py` or `trainer/baselines.py` "
          "rescores (cheap); changing the clip, the config or the budget retrains that model.", ""]
    from .io_utils import atomic_write_text

    atomic_write_text(out / "evaluation.md", "\n".join(L))


def _config_words(st: dict) -> str:
    """ "TrainConfig()" or the fields where the run's base config differs from it."""
    diff = {k: v for k, v in st["base_config"].items() if TrainConfig().to_json().get(k) != v and k not in RUN_FIELDS + ("minutes",)}
    return "`TrainConfig()` (the defaults)" if not diff else \
        "TrainConfig with " + ", ".join(f"`{k}={v}`" for k, v in diff.items())


def _verdict(main: list, base: list) -> list[str]:
    """Sentences comparing the model with the re-cut baseline, from the averages."""
    mm, rb = _per_length_means(main), _per_length_means(base, "recut")
    out = []
    for length in mm:
        if length in rb:
            a, b = mm[length], rb[length]
            out.append(f"At {length}, the model averages coverage {a['coverage']:.3f} and global diversity "
                       f"{a['global_diversity']:.4f} against the re-cut's {b['coverage']:.3f} and "
                       f"{b['global_diversity']:.4f}; harmonic mean {a['harmonic_mean']:.3f} against "
                       f"{b['harmonic_mean']:.3f}; jitter ratio {a['jitter_ratio']:.2f} against {b['jitter_ratio']:.2f}.")
    return (out + [""]) if out else []


def _ablation_section(res: list[dict], st: dict) -> list[str]:
    L = [f"## Ablation, {st['ablation_minutes']:g} minutes per model", "",
         "Every row changes one TrainConfig field of the default (the overrides column) and is trained for the "
         "same wall-clock budget on every clip, so a bigger network also gets fewer steps. Scores at 1x, averaged "
         "over the clips, then per clip.", ""]
    main_steps = [r["train"]["steps"] for r in res if r["job"]["group"] == "main"]
    abl_steps = [r["train"]["steps"] for r in res if r["job"]["group"] == "ablation" and r["job"]["config"] == "default"]
    if main_steps and abl_steps and st["ablation_minutes"] < st["minutes"]:
        L += [f"At {st['ablation_minutes']:g} minutes the default config made {np.mean(abl_steps):.0f} steps on average, "
              f"against {np.mean(main_steps):.0f} for the {st['minutes']:g}-minute main models: these models are far less "
              "trained than the main ones, so the ablation says which variant learns fastest in a short budget, not "
              "which is best once trained.", ""]
    body = []
    for name, what, over in st["ablation"]:
        pairs = [(r, row) for r, row in _rows(res, "ablation", name) if row["length"] == "1x"]
        if not pairs:
            continue
        steps = np.mean([r["train"]["steps"] for r, _ in pairs])
        rf = sorted({r["train"]["receptive_field"] for r, _ in pairs})
        params = sorted({r["train"]["parameters"] for r, _ in pairs})
        o = ", ".join(f"{k}={v}" for k, v in over.items()) or "-"
        body.append([name, o, "/".join(map(str, rf)), "/".join(f"{p:,}" for p in params), f"{steps:.0f}",
                     str(len(pairs))] + _cells(_mean([row for _, row in pairs])))
    L += _table(["config", "overrides", "RF", "params", "mean steps", "clips"] + _head(), body) + [""]
    clips = list(dict.fromkeys(_clip(r) for r, _ in _rows(res, "ablation")))
    body = []
    for name, _, _ in st["ablation"]:
        cells = {_clip(r): f"{row['coverage']:.3f} / {row['global_diversity']:.4f} / {row['harmonic_mean']:.3f}"
                 for r, row in _rows(res, "ablation", name) if row["length"] == "1x"}
        if cells:
            body.append([name] + [cells.get(c, "not run") for c in clips])
    L += ["Per clip, cov / gdiv / HM at 1x:", ""] + _table(["config"] + clips, body) + [""]

    L += ["### Sampling steps", "",
          f"The main models ({st['minutes']:g} minutes) sampled with DDIM over 50, then "
          f"{' and '.join(map(str, st['ablation_steps']))} steps (1000 = every step of the chain, eta 0), "
          "scored at 1x only (1000 steps are 20 times the network evaluations of 50); averages over the clips.", ""]
    body = []
    for k in [st["steps"]] + st["ablation_steps"]:
        pairs = [(r, row) for r, row in _rows(res, "main" if k == st["steps"] else "steps", steps=k) if row["length"] == "1x"]
        for length, mean in _per_length_means(pairs).items():
            body.append([str(k), length, str(len({_clip(r) for r, _ in pairs}))] + _cells(mean))
    L += _table(["steps", "len", "clips"] + _head(), body) + [""]

    L += ["### Receptive field against diversity", "",
          "The default and half / double receptive field rows of the ablation, per clip, at 1x (receptive field "
          "= depth x (kernel - 1) + 1 frames at 30 fps; the kernel is chosen per clip so that it comes nearest "
          "rf_scale x rf_fraction x the clip's length, rf_fraction from the clip's repetition, trainer/repetition.py); figure `receptive_field.png`.", ""]
    body = []
    for r, row in sorted(_rf_pairs(res), key=lambda p: (_clip(p[0]), p[0]["train"]["receptive_field"])):
        body.append([_clip(r), r["job"]["config"], str(r["train"]["receptive_field"]),
                     f"{row['global_diversity']:.4f}", f"{row['local_diversity']:.4f}", f"{row['coverage']:.3f}"])
    L += _table(["clip", "config", "RF", "gdiv", "ldiv", "cov"], body) + [""]
    return L


def _rf_pairs(res: list[dict]) -> list[tuple[dict, dict]]:
    names = [n for n, what, _ in ABLATION if n == "default" or "receptive" in what]
    return [(r, row) for r, row in _rows(res, "ablation") if r["job"]["config"] in names and row["length"] == "1x"]


def _figures(res: list[dict], st: dict, figs: Path, s: Settings) -> list[str]:
    """Draw the PNGs; returns the document's figure section."""
    from . import plots

    L = ["## Figures", ""]
    pts = [("main " + r["job"]["config"], _clip(r), row["global_diversity"], row["coverage"])
           for r, row in _rows(res, "main") if row["length"] == "1x"]
    pts += [(row["name"], _clip(r), row["global_diversity"], row["coverage"])
            for r, row in _rows(res, "baselines") if row["length"] == "1x"]
    pts += [("ablation " + r["job"]["config"], _clip(r), row["global_diversity"], row["coverage"])
            for r, row in _rows(res, "ablation") if row["length"] == "1x"]
    if pts:
        plots.coverage_vs_diversity(pts, figs / "coverage_vs_diversity.png", "1x length; one colour per config, one marker per clip")
        L += ["Coverage against global diversity, per config and clip (1x):", "",
              "![coverage against global diversity](evaluation/coverage_vs_diversity.png)", ""]
    curves: dict[str, dict[str, list]] = {}
    for r in res:
        j = r["job"]
        if j["group"] in ("main", "ablation") and r.get("losses"):
            label = f"{j['group']} {j['config']} ({j['minutes']:g} min)"
            curves.setdefault(_clip(r), {})[label] = r["losses"]
    if curves:
        plots.loss_curves(curves, figs / "losses.png")
        L += ["Training loss (mean x0 MSE of every 10 steps, as logged by `evaluate` around `Trainer.step`) "
              "against step, both axes logarithmic; the losses of other feature representations are over other "
              "channels, so only the shapes compare across them:", "", "![loss curves](evaluation/losses.png)", ""]
    rf = _rf_pairs(res)
    if rf:
        series: dict[str, list] = {}
        for r, row in rf:
            series.setdefault(_clip(r), []).append((r["train"]["receptive_field"], row["global_diversity"], row["coverage"]))
        plots.receptive_field(series, figs / "receptive_field.png")
        L += ["Receptive field against global diversity and coverage (ablation budget, 1x):", "",
              "![receptive field against diversity](evaluation/receptive_field.png)", ""]
    main = [r for r in res if r["job"]["group"] == "main"]
    if main:
        r = main[-1]
        motion = input_motion(r["job"]["clip"], TrainConfig.from_json(r["job"]["base"]).fps)
        gen = sampler(Path(r["folder"]) / "model", st["steps"], st["seed"], s.threads, False)
        samples = gen(2, motion.num_frames)
        plots.filmstrip([("input", motion)] + [(f"sample {b}", m) for b, m in enumerate(samples)],
                        figs / "filmstrip.png", title=f"{Path(r['job']['clip']).name}: root-centred, heading removed")
        L += [f"Poses of the input `{Path(r['job']['clip']).name}` and of samples 0 and 1 of its main model "
              f"({st['steps']} steps, seed {st['seed']}), 8 evenly spaced frames each, drawn from FK positions "
              "with the root moved to the origin and turned to face forward, seen across the horizontal axis along "
              "which the input's poses spread most:", "",
              "![filmstrip](evaluation/filmstrip.png)", ""]
    return L

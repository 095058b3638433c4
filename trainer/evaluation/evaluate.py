"""The evaluate command: train the default config on several clips, score it, the baselines and
the thesis' ablation, and write docs/evaluation.md (issue 6).

    python -m trainer evaluate [--clips FILE...] [--minutes M] [--out docs] [--ablation]
                               [--ablation-minutes m] [--quick] [--workers N] [--time-limit MIN]

The clips: by default every trainable clip of ../shared/bvh (trainer.evaluation.corpus.broad_set).
For every clip: score GenMM's outputs for it (../shared/peers, the peer baseline) and train TrainConfig() for M minutes (in-process, trainer.learn.train.Trainer), generate
5 samples at 1x and at 2x the clip's length (50 DDIM steps, seed 0) and score them with
trainer.motion.metrics.score against the clip at the training frame rate; score the copy and re-cut
baselines (trainer.evaluation.baselines) the same way. --ablation adds, at m minutes per model: cosine vs
linear schedule, 6D vs quaternion vs Euler, half / double depth, half / double receptive field
(rf_scale: the kernel follows it), and 50 / 100 / 1000 sampling steps on the main models,
all scored at 1x.

Everything is cached under runs/evaluate/ (--cache): one folder per trained model, named by a
hash of the clip's path and bytes and the config dict (budget included), holding the model
folder, checkpoint.pt, losses.json and one score file per sampling setting (whose key adds the
sample count, lengths, seed and the source of trainer/motion/metrics.py). A rerun retrains nothing it
has and resumes a model whose training stopped from its checkpoint. Each job is locked
(fcntl.flock) while it runs, so --workers N (or N copies of the command) share the work.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Callable

import numpy as np

from ..learn.config import TrainConfig
from ..learn.calibrate_variety import VARIETIES as CALIBRATION_VARIETIES
from ..learn.sample import default_variety
from ..learn.convergence import last_quarter_drop
from .cache import Busy, Job, Lock, Settings, file_sha256, job_dir, score_key
from ..errors import UserError
from ..io_utils import atomic_write_json


# The four clips the defaults were first tuned on (issue 3); the default set is the broad one.
TUNED_CLIPS = [
    "../shared/bvh/ganimator/Crab-dance-long.bvh",
    "../shared/bvh/Anytop/Chicken_IdlePecking.bvh",
    "../shared/bvh/ganimator/normal.bvh",
    "../shared/bvh/Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh",
]
QUICK = {"width": 32, "depth": 2, "time_dim": 32, "batch": 16}  # --quick's small network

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

    from ..learn.model import count_parameters, receptive_field
    from ..learn.clip import load_clip
    from ..learn.model_folder import write_model_dir
    from ..learn.train import CHECKPOINT, Trainer, pick_device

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


def ensure_calibrated(model: Path) -> None:
    """Calibrate a cached model's smoothing again when trainer.learn.calibrate's settings changed since
    it was trained (the calibration needs no training, so the model stays valid)."""
    from ..learn.calibrate import is_current, recalibrate

    if not is_current(json.loads((model / "manifest.json").read_text())):
        recalibrate(model)


def input_motion(clip: str, fps: float):
    """The clip as the trainer sees it: read and resampled down to `fps` when it is faster."""
    from ..learn.clip import load_clip

    return load_clip(clip, TrainConfig(fps=fps), 2).motion


def sampler(model: Path, steps: int, seed: int, threads: int, progress: bool, variety: float = 1.0):
    """generate(n, frames) -> n Motions from the model folder (trainer.learn.sample, onnxruntime);
    variety below 1 starts from the noised clip (trainer/learn/sdedit.py); each motion the kept one
    of the model's sampling.takes takes (trainer/learn/takes.py: the most novel of the near-best)."""
    from ..learn.manifest import load_model_dir
    from ..learn.sample import OnnxNet, clip_features, sample_takes
    from ..learn.takes import takes_for

    manifest, onnx_path = load_model_dir(model)
    net = OnnxNet(onnx_path, threads)
    clip = clip_features(model, manifest) if variety < 1 else None
    takes, reference = takes_for(model, manifest)

    def generate(n: int, frames: int):  # smoothed with the manifest's sigma, the kept one of its takes, as the app and `sample` do
        return sample_takes(manifest, net, n, frames, steps, seed, progress=progress, takes=takes, reference=reference,
                            variety=variety, clip=clip)[0]

    return generate


# --------------------------------------------------------------------------- one job
def run_job(s: Settings, job: Job) -> dict:
    """The job's result (from the cache when it is there): {"job", "rows", "train", "losses"}.
    Raises Busy when another process holds the model this job needs."""
    from .scoring import evaluate

    from .corpus import peer_key, peer_samples
    from ..motion.metrics import score

    folder = job_dir(s, job)
    steps = None if job.group in ("baselines", "peer") else job.steps
    factors = tuple(job.factors or s.factors)
    key = score_key(s, steps, factors) + (f"-{peer_key(job.clip, factors)}" if job.group == "peer" else "") \
        + (f"-variety{job.variety:g}" if job.variety is not None else "")
    out = folder / f"scores-{steps or job.group}-{key}.json"
    if out.is_file():
        return with_loss_drop(json.loads(out.read_text()), folder)
    cfg = job.train_config()
    motion = input_motion(job.clip, cfg.fps)
    result = {"job": dataclasses.asdict(job)}
    if job.group == "peer":
        rows = []
        for f in factors:
            samples = peer_samples(job.clip, f)
            rows.append({"name": job.config, "length": f"{f}x", "frames": samples[0].num_frames, **score(motion, samples)})
        result["rows"] = rows
    elif job.group == "baselines":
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
        ensure_calibrated(folder / "model")
        manifest = json.loads((folder / "model" / "manifest.json").read_text())
        variety = default_variety(manifest) if job.variety is None else job.variety
        gen = sampler(folder / "model", job.steps, s.seed, s.threads, s.progress, variety)
        result["variety_calibration"] = manifest["training"].get("variety_calibration")
        result["rows"] = [dict(r, steps=job.steps, variety=variety) for r in
                          evaluate(motion, gen, s.n, seed=s.seed, factors=factors, progress=s.progress)]
        result["train"] = json.loads((folder / "train.json").read_text())
        losses = folder / "losses.json"
        result["losses"] = thin(json.loads(losses.read_text())) if losses.is_file() else []
    result["folder"] = str(folder)
    atomic_write_json(out, result)
    return with_loss_drop(result, folder)


def with_loss_drop(result: dict, folder: Path) -> dict:
    """The result with train.loss_drop: the training's "budget:" signal (trainer.learn.convergence)
    computed from the 10-step means of folder/losses.json (None without a log or a train record)."""
    log = folder / "losses.json"
    if "train" in result and "loss_drop" not in result["train"]:
        rows = json.loads(log.read_text()) if log.is_file() else []
        result["train"]["loss_drop"] = last_quarter_drop([row[2] for row in rows], min_count=40)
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
            with Lock(folder / f"job-{job.steps if job.group not in ('baselines', 'peer') else job.group}.lock") as ok:
                if not ok:
                    waiting.append(i)
                    continue
                if s.progress:
                    print(f"[{len(done) + len(failed) + 1}/{len(jobs)}] {job.group}: {Path(job.clip).name}, "
                          f"{job.config}" + ("" if job.group in ("baselines", "peer") else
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
# --variety-sweep: the main models sampled at each variety (below 1 from the noised clip): the calibration's candidates
VARIETIES = CALIBRATION_VARIETIES


def plan(clips: list[str], base: TrainConfig, minutes: float, ablation_minutes: float | None,
         steps: int = 50, varieties: tuple[float, ...] = ()) -> list[Job]:
    """The peer, baselines and main models (at their calibrated variety) first, then the main models at each variety,
    then the step counts on the main models, then the ablation one config at a time over all
    clips (so a run stopped by --time-limit has whole rows); the varieties at every length, the
    step counts and the ablation at 1x only."""
    from .corpus import peer_files

    b = base.to_json()
    jobs = [Job("peer", c, config="GenMM", base=b) for c in clips if peer_files(c, 1) and peer_files(c, 2)]
    jobs += [Job("baselines", c, config="copy / re-cut", base=b) for c in clips]
    jobs += [Job("main", c, minutes=minutes, steps=steps, base=b) for c in clips]
    jobs += [Job("variety", c, f"variety {v:g}", minutes=minutes, steps=steps, base=b, variety=v)
             for v in varieties for c in clips]
    if ablation_minutes is not None:
        jobs += [Job("steps", c, minutes=minutes, steps=k, base=b, factors=(1,)) for k in ABLATION_STEPS for c in clips]
        for name, _, overrides in ABLATION:
            jobs += [Job("ablation", c, name, overrides(base), ablation_minutes, steps, b, (1,)) for c in clips]
    return jobs


def machine() -> dict:
    """The machine the numbers came from: CPU model and count, load, library versions."""
    import onnxruntime
    import torch

    from .bench import cpu_model

    return {"cpu": cpu_model("unknown"), "cores": os.cpu_count(), "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
            "load_average": [round(x, 2) for x in os.getloadavg()], "python": platform.python_version(),
            "torch": torch.__version__, "onnxruntime": onnxruntime.__version__, "platform": platform.platform()}


# --------------------------------------------------------------------------- command
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--clips", nargs="+", metavar="FILE", help="BVH clips (default: every trainable clip of ../shared/bvh)")
    p.add_argument("--minutes", type=float, help="training budget per main model (default 10; --quick 0.2)")
    p.add_argument("--ablation", action="store_true", help="also run the ablation")
    p.add_argument("--variety-sweep", action="store_true",
                   help=f"also sample the main models at variety {', '.join(f'{v:g}' for v in VARIETIES)} (from the noised clip)")
    p.add_argument("--ablation-minutes", type=float, help="training budget per ablation model (default minutes / 5)")
    p.add_argument("--quick", action="store_true", help="1 clip, 2 samples, a small network (to try the command)")
    p.add_argument("--out", help="folder for evaluation.md and evaluation/ (default docs; --quick runs/evaluate/quick)")
    p.add_argument("--cache", default="runs/evaluate", help="cache folder")
    p.add_argument("--workers", type=int, default=1, help="processes sharing the jobs")
    p.add_argument("--threads", type=int, default=0, help="torch/onnxruntime threads per worker (default: cores / workers)")
    p.add_argument("--seed", type=int, default=0, help="sampling seed of every score (the models are the same)")
    p.add_argument("--train-seed", type=int, default=0, help="training seed of every model (TrainConfig.seed: other models)")
    p.add_argument("--time-limit", type=float, help="start no training after this many minutes; the document lists what was left (default: no limit)")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # a helper process of --workers


def command_line(a: argparse.Namespace) -> list[str]:
    """The options of this run, spelt out (what the document quotes and --workers' helpers get)."""
    out = ["--clips", *a.clips, "--minutes", f"{a.minutes:g}"]
    if a.ablation:
        out += ["--ablation", "--ablation-minutes", f"{a.ablation_minutes:g}"]
    if a.variety_sweep:
        out.append("--variety-sweep")
    if a.quick:
        out.append("--quick")
    out += ["--cache", a.cache]
    if a.workers > 1:
        out += ["--workers", str(a.workers)]
    if a.threads:
        out += ["--threads", str(a.threads)]
    if a.time_limit is not None:
        out += ["--time-limit", f"{a.time_limit:g}"]
    if a.seed:
        out += ["--seed", str(a.seed)]
    if a.train_seed:
        out += ["--train-seed", str(a.train_seed)]
    return out


def run(args: argparse.Namespace) -> int:
    started = time.time()
    args.left_out = []
    if not args.clips and args.quick:
        args.clips = TUNED_CLIPS[1:2]
    elif not args.clips:
        from .corpus import survey

        checks = survey()
        args.clips = [c.path for c in checks if c.trainable]
        args.left_out = [[c.path, c.why] for c in checks if not c.trainable]
    args.minutes = args.minutes if args.minutes is not None else (0.2 if args.quick else 10.0)
    if args.ablation and args.ablation_minutes is None:
        args.ablation_minutes = args.minutes / 5
    if args.minutes <= 0 or (args.ablation and args.ablation_minutes <= 0) or args.workers < 1:
        raise UserError("--minutes and --ablation-minutes must be above 0, --workers at least 1")
    for c in args.clips:
        if not os.path.isfile(c):
            raise UserError(f"{c}: no such file")
    base = TrainConfig(**QUICK) if args.quick else TrainConfig()
    base.seed = args.train_seed
    s = Settings(cache=Path(args.cache), n=2 if args.quick else 5, seed=args.seed,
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
    jobs = plan(args.clips, base, args.minutes, args.ablation_minutes if args.ablation else None, s.steps,
                VARIETIES if args.variety_sweep else ())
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
              "settings": {"clips": args.clips, "left_out": args.left_out, "minutes": args.minutes, "ablation_minutes": args.ablation_minutes,
                           "n": s.n, "factors": list(s.factors), "seed": s.seed, "steps": s.steps,
                           "workers": args.workers, "threads": s.threads, "base_config": base.to_json(),
                           "ablation": [[n, what, o(base)] for n, what, o in ABLATION] if args.ablation else [],
                           "ablation_steps": list(ABLATION_STEPS) if args.ablation else [],
                           "varieties": list(VARIETIES) if args.variety_sweep else []},
              "results": results, "failures": failures}
    from .evaluate_doc import write_document

    write_document(report, out, s)
    print(f"wrote {out / 'evaluation.md'} ({len(results)} results, {len(failures)} failed) in "
          f"{(time.time() - started) / 60:.1f} min")
    return 0 if not failures else 1

"""The evaluate command's cache: what a job is, where its results live, and the locks that let
several processes share the jobs (trainer/evaluation/evaluate.py runs them).

A model's folder is named by a hash of the clip's path and bytes and the config dict (budget
included, run-only fields not); a score file by a hash of the sampling settings and the source
of the code that computes the scores, so changing a metric rescores and changing a config retrains.
"""
from __future__ import annotations

import dataclasses
import fcntl
import functools
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..learn.config import TrainConfig

PACKAGE = Path(__file__).resolve().parents[1]  # trainer/
RUN_FIELDS = ("device", "threads", "checkpoint_minutes")  # change how, not what, is trained: not in the key
# Fields added after a cache was made, at the value that trains what the cache holds: left out of the key
# while they have it, so the cached models stay valid.
NEUTRAL_FIELDS = {"temporal_blocks": 0, "tempo": 0.0, "drop_path": 0.0, "root_loss_weight": 1.0}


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

    group: str  # "main" | "ablation" | "steps" | "variety" | "baselines" | "peer"
    clip: str
    config: str = "default"
    overrides: dict = field(default_factory=dict)
    minutes: float = 0.0
    steps: int = 50
    base: dict = field(default_factory=dict)  # the config the overrides apply to (TrainConfig fields)
    factors: tuple[int, ...] | None = None  # sample lengths in clip lengths (None: Settings.factors)
    variety: float | None = None  # sampling's variety (trainer/learn/sdedit.py): 1 = from pure noise; None = the
    #                               model's calibrated default (manifest sampling.variety, trainer/learn/calibrate_variety.py)

    def train_config(self) -> TrainConfig:
        cfg = dataclasses.replace(TrainConfig.from_json(self.base), **self.overrides)
        cfg.minutes = float(self.minutes)
        return cfg


def file_sha256(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def clip_facts(clip: str, fps: float, up_axis: int | None) -> tuple[int, float]:
    """(frames at the training rate, repetition) of a clip: what cfg.resolved needs from it."""
    from ..learn.clip import load_clip

    c = load_clip(clip, dataclasses.replace(TrainConfig(), fps=fps, up_axis=up_axis))
    return c.z.shape[1], c.repetition


def model_key(clip: str, cfg: TrainConfig) -> str:
    """Hash of the clip's path and bytes and the config dict (minutes included, run-only fields not).
    An automatic drop path (-1) is keyed as the value it resolves to for the clip, so a model
    trained with that value set by hand, such as 0 before the automatic one existed, is found."""
    if cfg.drop_path < 0:
        cfg = dataclasses.replace(cfg, drop_path=cfg.resolved(*clip_facts(clip, cfg.fps, cfg.up_axis)).drop_path)
    c = {k: v for k, v in cfg.to_json().items() if k not in RUN_FIELDS and NEUTRAL_FIELDS.get(k, object()) != v}
    return _hash({"clip": os.path.normpath(clip), "sha256": file_sha256(clip), "config": c})


# the modules a score's key reads the code of (a model's scores follow its calibration, too)
SCORE_CODE = (PACKAGE / "motion" / "metrics.py", PACKAGE / "evaluation" / "baselines.py",
              PACKAGE / "learn" / "smoothing.py", PACKAGE / "learn" / "takes.py")
CALIBRATION_CODE = (PACKAGE / "learn" / "calibrate.py", PACKAGE / "learn" / "calibrate_variety.py")


def score_key(s: Settings, steps: int | None, factors: tuple[int, ...]) -> str:
    """Hash of what a score depends on besides the model: samples, lengths, seed, steps, metric code."""
    files = SCORE_CODE + (CALIBRATION_CODE if steps is not None else ())
    src = "".join(f.read_text() for f in files)
    return _hash({"n": s.n, "factors": list(factors), "seed": s.seed, "steps": steps, "smoothing": "manifest",
                  "code": hashlib.sha256(src.encode()).hexdigest()})


def job_dir(s: Settings, job: Job) -> Path:
    stem = Path(job.clip).stem
    if job.group in ("baselines", "peer"):  # they depend on the clip and its training frame rate only
        clip = {"clip": os.path.normpath(job.clip), "sha256": file_sha256(job.clip), "fps": job.train_config().fps}
        return s.cache / f"{job.group}-{stem}-{_hash(clip)}"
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

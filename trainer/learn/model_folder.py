"""The model folder: DIR/{model.onnx, manifest.json, clip.bvh, clip.f32} (MODEL_FILES), written
together from a Trainer and swapped in whole.

A run writes its checkpoints and its new model into the sibling folder .DIR.training
(staging_dir), which then replaces DIR as a whole (trainer.io_utils.swap_in): a kill at any moment
leaves DIR with the old model and its checkpoint or the new ones. A lock file .DIR.lock
(claim_out) keeps a second training out of DIR.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from .smoothing import DEFAULT_SMOOTHING

if TYPE_CHECKING:
    from .train import Trainer

MODEL_FILES = ("model.onnx", "manifest.json", "clip.bvh", "clip.f32")  # written together by write_model_dir


def staging_dir(out: Path) -> Path:
    """The sibling folder a run writes its checkpoints and its new model into, before it replaces `out`."""
    return out.parent / f".{out.name}.training"


def write_model_dir(out: Path, trainer: Trainer, calibrate: bool = True) -> dict:
    """Export the EMA network and replace the folder `out` as a whole with model.onnx, manifest.json,
    clip.bvh and clip.f32: they are written into staging_dir(out) (beside the run's checkpoint.pt,
    when it is there), every other entry of `out` is linked in, and the staging folder is swapped
    in for `out` (trainer.io_utils.swap_in), so a kill at any moment leaves either the old model
    or the new one. Then the folder is registered in web/public/models/index.json when it is there.
    calibrate: choose sampling.smoothing and sampling.variety for this model and clip
    (trainer.learn.calibrate and calibrate_variety; seconds of sampling); False writes
    DEFAULT_SMOOTHING and no variety (the app then starts from pure noise, variety 1)."""
    from ..motion.bvh import save_bvh
    from .export import export_onnx
    from ..io_utils import atomic_write_bytes, atomic_write_json, carry_over, swap_in
    from .manifest import build_manifest, register_model

    clip, cfg = trainer.clip, trainer.cfg
    C, F = clip.z.shape
    onnx_bytes, model = export_onnx(trainer.ema, C, cfg)
    manifest = build_manifest(
        name=out.resolve().name, skeleton=clip.motion.skeleton, frame_time=clip.motion.frame_time,
        source_frame_time=clip.source_frame_time, spec=clip.spec, mean=clip.mean, std=clip.std,
        start=clip.start, diffusion=trainer.diffusion.describe(), model=model,
        training={"source_file": os.path.basename(clip.source), "clip_frames": int(F), "config": cfg.to_json(),
                  "steps": int(trainer.step_count), "seconds": round(float(trainer.elapsed), 3),
                  "final_loss": float(trainer.last_loss) if math.isfinite(trainer.last_loss) else 0.0,
                  "crop_frames": int(trainer.L), "repetition": round(float(clip.repetition), 4),
                  "run": trainer.run_id},
        sampling={"steps": 50, "eta": 0.0, "smoothing": DEFAULT_SMOOTHING}, clip={"bvh": "clip.bvh", "features": "clip.f32"})
    if calibrate:
        from .calibrate import calibrate_manifest
        from .sample import OnnxNet

        calibrate_manifest(manifest, OnnxNet(onnx_bytes), clip.motion, clip_z=clip.z.astype(np.float64))
    staging = staging_dir(out)
    staging.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(staging / "model.onnx", onnx_bytes)
    atomic_write_bytes(staging / "clip.f32", np.ascontiguousarray(clip.z, dtype="<f4").tobytes())
    save_bvh(clip.motion, staging / "clip.bvh")
    atomic_write_json(staging / "manifest.json", manifest)
    carry_over(out, staging, skip=set(MODEL_FILES))  # a checkpoint.pt of the run in staging stays the run's
    swap_in(staging, out)
    register_model(out, manifest)
    return manifest


def claim_out(out: Path):
    """Check, before any work, that `out` can be written and take its lock (a FolderLock beside
    it); UserError naming the problem, or the process that trains into it already."""
    from ..io_utils import FolderLock

    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: is a file, expected a model folder")
    lock = FolderLock(out.parent / f".{out.name}.lock")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        owner = lock.acquire()
        if owner is None and out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
            lock.release()
            raise PermissionError(13, "Permission denied")
    except OSError as e:
        raise UserError(f"{out}: cannot write this model folder ({e.strerror or e})") from None
    if owner is not None:
        raise UserError(f"{out}: another training is writing into this folder ({owner}); wait for it or stop it")
    try:
        staging_dir(out).mkdir(exist_ok=True)
    except OSError as e:
        lock.release()
        raise UserError(f"{staging_dir(out)}: cannot write beside the model folder ({e.strerror or e})") from None
    return lock

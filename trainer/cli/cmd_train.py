"""The train command: one BVH clip in, DIR/{model.onnx, manifest.json, clip.bvh, clip.f32} out.

    python -m trainer train INPUT.bvh --out DIR [--minutes M] [--seed S] [--fps N] [--resume]
                                      [--device auto|cpu|cuda] [any TrainConfig field as a flag]

Steps: read the BVH; resample to cfg.fps when the clip is faster; features (trainer.motion.features);
normalise per channel; train the x0-predicting Denoiser on random temporal crops (Adam, warm-up
then cosine decay, EMA, gradient clipping) until the time budget or cfg.max_steps; export the
EMA weights. The run's checkpoint.pt is written atomically every cfg.checkpoint_minutes, at the
end and on Ctrl-C, SIGTERM or SIGHUP (which then export what they have), into the sibling folder
.DIR.training, where the new model is written too before that folder replaces DIR as a whole: a
kill at any moment leaves DIR with the old model and its checkpoint or the new ones. A lock file
.DIR.lock keeps a second training out of DIR. --resume continues from the checkpoint (an
unfinished run's first) after checking it is this clip's; --minutes is the total budget across runs. The same seed and max_steps give the same weights; a run bounded only by
--minutes is not bit-reproducible, because its learning-rate schedule follows the clock.

The clip is read by trainer.learn.clip, trained by trainer.learn.train and written into the model
folder by trainer.learn.model_folder; this module is the command around them.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import signal
import time
from pathlib import Path

from ..errors import UserError
from ..learn.clip import load_clip
from ..learn.config import TrainConfig, add_config_arguments, config_from_args
from ..learn.model_folder import claim_out, staging_dir, write_model_dir
from ..learn.smoothing import DEFAULT_SMOOTHING
from ..learn.train import CHECKPOINT, Trainer, pick_device

RESUME_OVERRIDES = ("minutes", "max_steps", "device", "threads", "checkpoint_minutes")


def add_arguments(p: argparse.ArgumentParser) -> None:
    io_ = p.add_argument_group("input and output")
    io_.add_argument("input", help="the BVH clip to learn from")
    io_.add_argument("--out", required=True, help="model folder to write (model.onnx, manifest.json, clip.bvh, clip.f32); "
                                                 "under web/public/models/ the web app lists it")
    kept = ", ".join("--" + k.replace("_", "-") for k in RESUME_OVERRIDES)
    io_.add_argument("--resume", action="store_true",
                     help=f"continue from OUT/checkpoint.pt with its config (of the flags, only {kept} change it)")
    io_.add_argument("--quiet", action="store_true", help="no progress (on a terminal a bar, in a file or pipe a line per 5 %%)")
    add_config_arguments(p)


def next_steps(out: Path, manifest: dict) -> str:
    """What to open after training: the web app, which lists the model when `out` is under
    web/public/models/ (else the model's two files are dropped onto the page), and the sample
    command."""
    from ..learn.manifest import site_path

    name = manifest["name"]
    lines = ["next:", "  watch variations in the browser: npm start, then open http://127.0.0.1:5173"]
    if site_path(out) is not None:
        lines.append(f"    and pick the model {name!r} (training listed it in web/public/models/index.json)")
    else:
        lines += [f"    and drop the files of {out} onto the page (model.onnx and manifest.json at least)",
                  f"    (or train with --out web/public/models/{name} and the app lists the model)"]
    lines.append(f"  write variations as BVH files: npm run trainer -- sample {out} --n 5 --out samples/{name}")
    lines.append(f"  sample with fewer network calls (a crowd, a slow machine): npm run trainer -- distill {out}")
    return "\n".join(lines)


AUTO_VALUES = {"kernel": 0, "rf_fraction": 0.0, "drop_path": -1.0}  # flags whose value means "choose for the clip"


@contextlib.contextmanager
def signals_as_interrupt():
    """SIGTERM (timeout, a job scheduler, kill) and SIGHUP (a closed terminal) raise
    KeyboardInterrupt as Ctrl-C does, so they too end with a checkpoint, an export and status 130."""
    def handler(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def load_checkpoint(path: Path) -> dict:
    import torch

    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a truncated or foreign file: pickle, zip and torch errors alike
        raise UserError(f"{path}: not a readable checkpoint ({type(e).__name__}: {str(e).splitlines()[0][:120]})") from None
    if not isinstance(state, dict) or "config" not in state or "ema" not in state:
        raise UserError(f"{path}: not a checkpoint of this trainer")
    return state


def resumed_config(args: argparse.Namespace, state: dict, path: Path) -> TrainConfig:
    """The checkpoint's config with RESUME_OVERRIDES from the flags; UserError when another flag
    asks for a value the checkpoint was not trained with."""
    saved = TrainConfig.from_json(state["config"])
    for f in dataclasses.fields(TrainConfig):
        v = getattr(args, f.name, None)
        if v is None or f.name in RESUME_OVERRIDES or AUTO_VALUES.get(f.name) == v or v == getattr(saved, f.name):
            continue
        flag = "--" + f.name.replace("_", "-")
        raise UserError(f"{path}: this checkpoint was trained with {flag} {getattr(saved, f.name)}, not {v} "
                        f"(drop the flag to resume, or train again without --resume)")
    over = {k: getattr(args, k) for k in RESUME_OVERRIDES if getattr(args, k, None) is not None}
    return dataclasses.replace(saved, **over)


def resume_into(trainer: Trainer, state: dict, path: Path) -> None:
    """Load the checkpoint's weights; UserError when it belongs to another clip or network."""
    clip = trainer.clip
    if state.get("clip", clip.fingerprint()) != clip.fingerprint():
        raise UserError(f"{path}: this checkpoint was trained on another clip ({state.get('clip_name')}, "
                        f"{state['clip'].split(':')[0]} channels x frames), not {os.path.basename(clip.source)} "
                        f"({clip.fingerprint().split(':')[0]}); train without --resume or resume with its clip")
    try:
        trainer.load_state_dict(state)
    except (RuntimeError, KeyError, ValueError) as e:
        raise UserError(f"{path}: this checkpoint does not fit the network for this clip "
                        f"({str(e).splitlines()[0][:120]}); train without --resume") from None


def run(args: argparse.Namespace) -> int:
    started = time.monotonic()  # --minutes bounds the whole run from here: loading, training and export
    out = Path(args.out)
    lock = claim_out(out)
    staging = staging_dir(out)
    try:
        with signals_as_interrupt():
            return _train(args, out, staging, started)
    finally:
        with contextlib.suppress(OSError):
            staging.rmdir()  # only when empty: nothing was trained
        lock.release()


CALIBRATION_SHARE = 0.5  # a calibration that would take more of the training time than this is left for later


def share_budget(trainer: Trainer, started: float) -> tuple[float, str]:
    """Set the trainer's budget to what --minutes leaves once the time spent so far (loading) and
    the calibration's estimate are taken off; (that estimate, one line saying so). When the
    calibration would take more than CALIBRATION_SHARE of what is left (a budget of a minute or
    two), the whole of it goes to training and the export is not calibrated (`trainer calibrate`
    does it later): a model that calibrated instead of learning would be no use."""
    calib = trainer.calibration_seconds()
    spent = time.monotonic() - started
    total = trainer.cfg.minutes * 60
    left = max(0.0, total - trainer.elapsed - spent)
    if calib > CALIBRATION_SHARE * left:
        trainer.budget_s = trainer.elapsed + left
        return calib, (f"budget {total / 60:g} min for the whole run: loading took {spent:.0f} s, {left / 60:.1f} min "
                       f"are left for training; calibrating the export would take about {calib:.0f} s of them, so it "
                       f"is left for later")
    train = left - calib
    trainer.budget_s = trainer.elapsed + train
    return calib, (f"budget {total / 60:g} min for the whole run: loading took {spent:.0f} s, about {calib:.0f} s are "
                   f"kept for calibrating the export, {train / 60:.1f} min are left for training")


def _train(args: argparse.Namespace, out: Path, staging: Path, started: float) -> int:
    from ..learn.model import count_parameters, receptive_field

    ckpt_path = staging / CHECKPOINT  # a run's checkpoints stay beside its model until the two replace `out`
    cfg = config_from_args(args)
    state = None
    if args.resume:
        src = ckpt_path if ckpt_path.is_file() else out / CHECKPOINT  # an unfinished run's first
        if not src.is_file():
            raise UserError(f"{out / CHECKPOINT}: --resume needs a checkpoint, there is none")
        state = load_checkpoint(src)
        cfg = resumed_config(args, state, src)
    elif ckpt_path.is_file():
        print(f"starting afresh: the checkpoint of an unfinished run in {staging} is replaced (--resume continues it)")
    cfg.validate()
    auto_drop = cfg.drop_path < 0
    device = pick_device(cfg.device)
    clip = load_clip(args.input, cfg)
    trainer = Trainer(cfg, clip, device)
    cfg = trainer.cfg
    if state is not None:
        resume_into(trainer, state, src)
    elapsed_before = trainer.elapsed
    C, F = clip.z.shape
    drop = f"drop path {cfg.drop_path:g}"
    if auto_drop:
        drop += f" (automatic: the clip is {F / receptive_field(cfg):.1f} receptive fields long)"
    print(f"clip {os.path.basename(args.input)}: {F} frames at {clip.motion.fps:.4g} fps, {C} feature channels; "
          f"network {count_parameters(trainer.net):,} parameters, receptive field {receptive_field(cfg)} frames "
          f"({receptive_field(cfg) / F:.2f} of the clip, which repeats itself {clip.repetition:.2f}), crops of {trainer.L} frames, "
          f"{drop}, device {device}", flush=True)
    calib, line = share_budget(trainer, started)
    print(line, flush=True)
    interrupted = False
    try:
        trainer.fit(ckpt_path, progress=not args.quiet)
    except KeyboardInterrupt as e:
        interrupted = True
        why = f" ({e.args[0]})" if e.args else ""
        print(f"\ninterrupted{why} at step {trainer.step_count}: saving a checkpoint and exporting what it has", flush=True)
    trainer.save_checkpoint(ckpt_path)
    left = cfg.minutes * 60 - elapsed_before - (time.monotonic() - started)
    calibrate = left >= calib
    manifest = write_model_dir(out, trainer, calibrate)
    from ..learn.calibrate import describe_calibration

    if calibrate:
        print("\n".join(describe_calibration(manifest)))
    else:
        print(f"output smoothing, variety and steps: the default sigma {DEFAULT_SMOOTHING:g}, variety 1 (from noise) "
              f"and 50 DDIM steps, "
              f"not calibrated: --minutes left "
              f"{max(0.0, left):.0f} s of the {calib:.0f} s it takes (python -m trainer calibrate {out} does it later)")
    print(f"wrote {out}/model.onnx, manifest.json, clip.bvh, clip.f32 after {trainer.step_count} steps "
          f"({trainer.elapsed / 60:.1f} min), final loss {trainer.last_loss:.4f}")
    print(next_steps(out, manifest))
    from ..learn.convergence import describe as describe_budget, last_quarter_drop

    print(describe_budget(last_quarter_drop(trainer.run_losses), cfg.minutes, cfg.max_steps, str(out)))
    return 130 if interrupted else 0

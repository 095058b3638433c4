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
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import hashlib
import io
import math
import os
import secrets
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import TrainConfig, add_config_arguments, config_from_args
from ..errors import UserError
from ..motion.features import FORWARD0, FeatureSpec, encode, make_spec
from ..motion.motion import Motion
from .manifest import schema_limit
from .smoothing import DEFAULT_SMOOTHING

CHECKPOINT = "checkpoint.pt"
CALIBRATION_STEPS = 50  # the DDIM steps trainer.learn.calibrate samples with
MODEL_FILES = ("model.onnx", "manifest.json", "clip.bvh", "clip.f32")  # written together by write_model_dir
# What one run trains on at most (docs/reliability.md, measured): a step of the default network costs
# about 1 s on a CPU core at either cap, so 10 minutes still make some 600 steps; beyond them a run
# is hours, not minutes, and the clip is refused in one line before any work.
# The values are the manifest schema's maximums, so that every model the trainer writes passes it.
MAX_CLIP_FRAMES = schema_limit("training", "clip_frames", "maximum")  # 2000, at the training frame rate
MAX_JOINTS = schema_limit("$defs/skeleton", "names", "maxItems")  # 1000
MAX_FRAME_TIME = schema_limit("frame_time", "maximum")  # 10 s per frame (0.1 fps)
MAX_RECEPTIVE_FIELD = schema_limit("model", "receptive_field", "maximum")  # 4096 frames


# --------------------------------------------------------------------------- data
@dataclass
class Clip:
    """The training clip at training fps and its features. x: (C, F) float64 raw features,
    z: (C, F) float32 normalised, mean/std: (C,)."""

    source: str
    motion: Motion
    source_frame_time: float
    spec: FeatureSpec
    x: np.ndarray
    z: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    start: dict
    repetition: float  # trainer.motion.repetition.repetition of the motion: picks the automatic receptive field

    def fingerprint(self) -> str:
        """Names these exact features: a checkpoint records it, and --resume refuses another clip's."""
        return f"{self.z.shape[0]}x{self.z.shape[1]}:" + hashlib.sha256(self.z.tobytes()).hexdigest()[:16]


def normalization(x: np.ndarray, spec: FeatureSpec, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel mean and std over the clip, (C,) each. A channel's std is floored at `floor`
    times the largest std among channels of its slice kind (so a joint that hardly moves is not
    blown up into noise); a channel that never changes gets std 1."""
    mean, std = x.mean(axis=1), x.std(axis=1)
    out = std.copy()
    for kind in {s.kind for s in spec.slices}:
        idx = np.concatenate([np.arange(s.offset, s.offset + s.size) for s in spec.of_kind(kind)])
        out[idx] = np.maximum(std[idx], floor * std[idx].max())
    out[(std == 0) | (out < 1e-8)] = 1.0
    return mean, out


def load_clip(path: str, cfg: TrainConfig, min_frames: int | None = None) -> Clip:
    """Read, resample and encode; UserError (writing nothing) when the clip cannot be trained on.
    min_frames: default, that of the network cfg gives for this clip (trainer.learn.model.min_frames)."""
    from ..motion.bvh import read_bvh
    from .model import min_frames as net_min_frames
    from ..motion.repetition import repetition

    if not os.path.isfile(path):
        raise UserError(f"{path}: no such file")
    motion = read_bvh(path)
    source_ft = motion.frame_time
    check_size(path, motion, cfg.fps)
    if motion.fps > cfg.fps * 1.01:  # 30.0003 fps (Frame Time 0.033333) is 30
        from ..motion.resample import resample

        motion = resample(motion, cfg.fps)
    F = motion.num_frames
    rep = repetition(motion, cfg.up_axis) if F >= 2 else 0.0
    if min_frames is None:
        from .model import receptive_field

        resolved = cfg.resolved(F, rep)
        if receptive_field(resolved) > MAX_RECEPTIVE_FIELD:
            raise UserError(f"the network's receptive field is {receptive_field(resolved)} frames; at most "
                            f"{MAX_RECEPTIVE_FIELD} (manifest schema): use a smaller --kernel, --depth or --rf-scale")
        min_frames = net_min_frames(resolved)
    if F < min_frames:
        raise UserError(f"{path}: the clip has {F} frames at {motion.fps:.4g} fps; this network needs at least "
                        f"{min_frames} (use a smaller --depth or --kernel)")
    if F < 2 or np.all(motion.data.max(axis=0) - motion.data.min(axis=0) == 0):
        raise UserError(f"{path}: no motion to learn: every channel is constant over all {F} frames")
    spec = make_spec(motion, cfg.representation, cfg.root_encoding, cfg.up_axis, cfg.contacts)
    x, start = encode(motion, spec)
    mean, std = normalization(x, spec, cfg.std_floor)
    z = ((x - mean[:, None]) / std[:, None]).astype(np.float32)
    return Clip(path, motion, source_ft, spec, x, z, mean, std, start, rep)


def check_size(path: str, motion: Motion, fps: float) -> None:
    """UserError, before any resampling or encoding, for a clip beyond MAX_FRAME_TIME, MAX_JOINTS or
    (at the training frame rate) MAX_CLIP_FRAMES."""
    ft, J = motion.frame_time, motion.skeleton.num_joints
    if ft > MAX_FRAME_TIME:
        raise UserError(f"{path}: Frame Time is {ft:g} s; at most {MAX_FRAME_TIME:g} s per frame "
                        f"({1 / MAX_FRAME_TIME:g} fps) is an animation to train on")
    if J > MAX_JOINTS:
        raise UserError(f"{path}: the skeleton has {J} joints; at most {MAX_JOINTS} are trained on "
                        f"(docs/reliability.md)")
    frames = motion.num_frames if motion.fps <= fps * 1.01 else round((motion.num_frames - 1) * ft * fps) + 1
    if frames > MAX_CLIP_FRAMES:
        raise UserError(f"{path}: the clip is {frames} frames at {min(fps, motion.fps):.4g} fps; at most "
                        f"{MAX_CLIP_FRAMES} are trained on (docs/reliability.md): cut the clip or lower --fps")


def crop_length(cfg: TrainConfig, clip_frames: int) -> int:
    """cfg.crop_frames, or 1.5 receptive fields (at least 64); never more than the clip. cfg resolved."""
    from .model import receptive_field

    n = cfg.crop_frames or max(64, int(1.5 * receptive_field(cfg)))
    return max(2, min(n, clip_frames))


def tempo_versions(cfg: TrainConfig, clip: Clip) -> list[np.ndarray]:
    """The normalised features (C, F_s) float32 that crops are cut from: [clip.z] without tempo
    augmentation, else the clip at each speed of trainer.learn.tempo.tempo_speeds(cfg.tempo), with the
    clip's own normalisation."""
    from .tempo import tempo_features, tempo_speeds

    speeds = tempo_speeds(cfg.tempo)
    if len(speeds) == 1:
        return [clip.z]
    xs = tempo_features(clip.motion, clip.spec, speeds)
    return [((x - clip.mean[:, None]) / clip.std[:, None]).astype(np.float32) for x in xs]


# --------------------------------------------------------------------------- losses
class Losses:
    """x0 MSE plus the optional velocity, FK and foot-contact terms (TrainConfig weights).

    FK positions are root-relative (the root at the origin, turned by the root_rotation channels:
    the tilt without heading for root_encoding "heading"), computed in torch from the
    denormalised 6D features and divided by the rest size. The contact term
    penalises, where the clip's contact channel is 1, the planar speed of that joint: its
    root-relative displacement plus the root's planar displacement (both in the heading frame)."""

    def __init__(self, cfg: TrainConfig, clip: Clip, device):
        import torch

        self.cfg, self.spec = cfg, clip.spec
        self.mean = torch.tensor(clip.mean, dtype=torch.float32, device=device)[None, :, None]
        self.std = torch.tensor(clip.std, dtype=torch.float32, device=device)[None, :, None]
        if (cfg.fk_loss or cfg.contact_loss) and clip.spec.representation != "6d":
            raise UserError("config fk_loss/contact_loss: need representation 6d")
        skel = clip.motion.skeleton
        self.parents = [int(p) for p in skel.parents]
        offs = np.broadcast_to(skel.offsets, (1, skel.num_joints, 3)).copy()
        for j, a, v in clip.spec.static_positions:
            offs[0, int(j), int(a)] = v
        self.offsets = torch.tensor(offs, dtype=torch.float32, device=device)
        self.scale = 1.0 / skel.rest_size()
        self.up = clip.spec.up_axis

    def __call__(self, pred, x0, weight=None):
        """pred, x0: (B, C, L); weight: (B,) per-crop weight of the x0 term (None: 1)."""
        import torch.nn.functional as F

        if weight is None:
            loss = F.mse_loss(pred, x0)
        else:
            loss = (((pred - x0) ** 2).mean(dim=(1, 2)) * weight).mean()
        parts = {"x0": loss}
        if self.cfg.velocity_loss:
            parts["velocity"] = F.mse_loss(pred.diff(dim=2), x0.diff(dim=2))
            loss = loss + self.cfg.velocity_loss * parts["velocity"]
        if self.cfg.fk_loss or self.cfg.contact_loss:
            p_pos, g_pos = self.positions(pred), self.positions(x0)
            if self.cfg.fk_loss:
                parts["fk"] = F.mse_loss(p_pos, g_pos)
                loss = loss + self.cfg.fk_loss * parts["fk"]
            if self.cfg.contact_loss:
                parts["contact"] = self.contact(pred, p_pos, x0)
                loss = loss + self.cfg.contact_loss * parts["contact"]
        return loss, parts

    def positions(self, z):
        """(B, C, L) normalised features -> (B, L, J, 3) root-relative joint positions / rest size."""
        import torch

        x = z * self.std + self.mean
        B, _, L = x.shape
        J = len(self.parents)
        trans = self.offsets.expand(B * L, J, 3).clone()
        rots = [None] * J
        for s in self.spec.slices:
            v = x[:, s.offset:s.offset + s.size].permute(0, 2, 1).reshape(B * L, s.size)
            if s.kind in ("root_rotation", "rotation"):
                rots[s.joint] = _sixd_to_matrix(v)
            elif s.kind == "position":
                trans[:, s.joint] = v
        eye = torch.eye(3, device=x.device).expand(B * L, 3, 3)
        glob, pos = [None] * J, [None] * J
        for j, p in enumerate(self.parents):
            R = rots[j] if rots[j] is not None else eye
            if p < 0:
                glob[j], pos[j] = R, torch.zeros_like(trans[:, 0])
            else:
                glob[j] = glob[p] @ R
                pos[j] = pos[p] + (glob[p] @ trans[:, j, :, None])[..., 0]
        return torch.stack(pos, dim=1).reshape(B, L, J, 3) * self.scale

    def contact(self, pred_z, pos, x0_z):
        import torch

        x = pred_z * self.std + self.mean
        g = x0_z * self.std + self.mean
        vel = self.spec.slice("root_velocity")
        root = x[:, vel.offset:vel.offset + 2, :-1].permute(0, 2, 1) * self.scale  # (B, L-1, 2) side, forward
        up = np.eye(3)[self.up]
        fwd = FORWARD0[self.up]
        axes = torch.tensor(np.stack([np.cross(up, fwd), fwd], axis=1), dtype=x.dtype, device=x.device)  # (3, 2)
        d = pos.diff(dim=1)  # (B, L-1, J, 3)
        total = 0.0
        for s in self.spec.of_kind("contact"):
            on = (g[:, s.offset, :-1] > 0.5).float()  # (B, L-1)
            step = d[..., s.joint, :] @ axes + root  # (B, L-1, 2) planar displacement in the heading frame
            total = total + (on * (step ** 2).sum(-1)).mean()
        return total / max(1, len(self.spec.of_kind("contact")))


def _sixd_to_matrix(d6):
    """(N, 6) -> (N, 3, 3), Gram-Schmidt, the same as trainer.motion.rotations.sixd_to_matrix."""
    import torch

    a1, a2 = d6[:, 0:3], d6[:, 3:6]
    b1 = a1 / a1.norm(dim=1, keepdim=True).clamp_min(1e-8)
    a2 = a2 - (b1 * a2).sum(dim=1, keepdim=True) * b1
    b2 = a2 / a2.norm(dim=1, keepdim=True).clamp_min(1e-8)
    return torch.stack([b1, b2, torch.cross(b1, b2, dim=1)], dim=-1)
# --------------------------------------------------------------------------- training
def pick_device(name: str) -> str:
    import torch

    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise UserError("--device cuda: no CUDA device is available (use --device auto or cpu)")
    return name


class Trainer:
    """Network, EMA copy, optimiser and crop/noise generator of one run; step() is one update."""

    def __init__(self, cfg: TrainConfig, clip: Clip, device: str = "cpu"):
        import copy

        import torch

        from .diffusion import Diffusion
        from .model import Denoiser

        cfg = cfg.resolved(clip.z.shape[1], clip.repetition)
        self.cfg, self.clip, self.device = cfg, clip, device
        if cfg.threads and device == "cpu":
            torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        C, F = clip.z.shape
        self.diffusion = Diffusion(cfg.schedule, cfg.timesteps)
        self.net = Denoiser(C, cfg, self.diffusion.alphas_cumprod).to(device)
        self.ema = copy.deepcopy(self.net).requires_grad_(False)
        self.opt = torch.optim.AdamW(self.net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        for block in self.net.blocks:  # drop path draws from the checkpointed generator: resume is exact
            block.generator = self.gen
        w = np.minimum(1.0 / (1.0 - self.diffusion.alphas_cumprod), max(1.0, cfg.loss_weight_cap))
        self.loss_weight = torch.tensor(w, dtype=torch.float32, device=device)  # (T,)
        self.L = crop_length(cfg, F)
        zs = tempo_versions(cfg, clip)
        self.data = torch.tensor(np.concatenate(zs, axis=1), device=device)
        self.start_weights = None  # None: uniform crop starts over the one clip
        if len(zs) > 1 or cfg.crop_sampling == "even":
            from .crops import segment_start_weights

            lengths = [z.shape[1] for z in zs]
            self.start_weights = torch.tensor(segment_start_weights(lengths, self.L, cfg.crop_sampling == "even"))
        self.losses = Losses(cfg, clip, device)
        self.step_count, self.elapsed, self.last_loss = 0, 0.0, float("nan")
        self.run_id = secrets.token_hex(8)  # the checkpoint and the manifest of one run both carry it
        self.budget_s: float | None = None  # seconds of training in all; None: cfg.minutes (run() sets the rest of the run's)

    def lr_at(self, progress: float) -> float:
        """Linear warm-up over cfg.warmup_steps, then cosine from lr to lr * lr_final as progress
        (fraction of the budget used, 0..1) goes to 1."""
        c = self.cfg
        warm = min(1.0, (self.step_count + 1) / max(1, c.warmup_steps))
        decay = c.lr_final + (1 - c.lr_final) * 0.5 * (1 + math.cos(math.pi * min(max(progress, 0.0), 1.0)))
        return c.lr * warm * decay

    def batch(self):
        """Random crops x0 (B, C, L), steps t (B,) and noise (B, C, L), from the run's generator."""
        import torch

        B, (C, F) = self.cfg.batch, self.data.shape
        if self.start_weights is None:
            starts = torch.randint(0, F - self.L + 1, (B,), generator=self.gen)
        else:
            starts = torch.multinomial(self.start_weights, B, replacement=True, generator=self.gen)
        t = torch.randint(0, self.diffusion.T, (B,), generator=self.gen)
        noise = torch.randn((B, C, self.L), generator=self.gen).to(self.device)
        idx = (starts[:, None] + torch.arange(self.L)[None]).to(self.device)
        x0 = self.data[:, idx].permute(1, 0, 2)
        return x0, t.to(self.device), noise

    def step(self, progress: float) -> float:
        """One optimiser step; returns the loss."""
        import torch

        self.net.train()
        for g in self.opt.param_groups:
            g["lr"] = self.lr_at(progress)
        x0, t, noise = self.batch()
        x_t = self.diffusion.q_sample(x0, t, noise)
        weight = self.loss_weight[t] if self.cfg.loss_weight_cap > 1 else None
        loss, _ = self.losses(self.net(x_t, t.float()), x0, weight)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.cfg.grad_clip:
            torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.cfg.grad_clip)
        self.opt.step()
        self.step_count += 1
        d = min(self.cfg.ema_decay, (1 + self.step_count) / (10 + self.step_count))
        with torch.no_grad():
            for pe, p in zip(self.ema.parameters(), self.net.parameters()):
                pe.mul_(d).add_(p.detach(), alpha=1 - d)
        self.last_loss = float(loss.detach())
        return self.last_loss

    def state_dict(self) -> dict:
        return {"config": self.cfg.to_json(), "model": self.net.state_dict(), "ema": self.ema.state_dict(),
                "optimizer": self.opt.state_dict(), "step": self.step_count, "elapsed": self.elapsed,
                "last_loss": self.last_loss, "generator": self.gen.get_state(), "run": self.run_id,
                "clip": self.clip.fingerprint(), "clip_name": os.path.basename(self.clip.source)}

    def load_state_dict(self, s: dict) -> None:
        self.net.load_state_dict(s["model"])
        self.ema.load_state_dict(s["ema"])
        self.opt.load_state_dict(s["optimizer"])
        self.step_count, self.elapsed, self.last_loss = s["step"], s["elapsed"], s["last_loss"]
        self.gen.set_state(s["generator"])
        self.run_id = s.get("run", self.run_id)

    def save_checkpoint(self, path: Path) -> None:
        import torch

        from ..io_utils import atomic_write_bytes

        buf = io.BytesIO()
        torch.save(self.state_dict(), buf)
        atomic_write_bytes(path, buf.getvalue())

    def budget(self) -> float:
        """Seconds of training in all (across --resume): budget_s, or cfg.minutes."""
        return self.cfg.minutes * 60 if self.budget_s is None else self.budget_s

    def progress(self) -> float:
        c = self.cfg
        if c.max_steps:
            return self.step_count / c.max_steps
        return self.elapsed / max(1e-9, self.budget())

    def done(self) -> bool:
        c = self.cfg
        return (c.max_steps and self.step_count >= c.max_steps) or self.elapsed >= self.budget()

    def calibration_seconds(self) -> float:
        """About how long calibrating this model's smoothing takes: the network once on the
        calibration's batch at the clip's length, timed, times its sampler steps."""
        import torch

        from .calibrate import SAMPLES

        C, F = self.clip.z.shape
        x = torch.zeros(SAMPLES, C, F, device=self.device)
        t = torch.zeros(SAMPLES, device=self.device)
        t0 = time.monotonic()
        with torch.no_grad():
            self.ema.eval()(x, t)
        return CALIBRATION_STEPS * (time.monotonic() - t0)

    def fit(self, checkpoint: Path | None = None, progress: bool = True) -> None:
        """Train until cfg.max_steps or the time budget; checkpoint every cfg.checkpoint_minutes."""
        from .progress import Progress

        c = self.cfg
        by_steps = bool(c.max_steps)
        total = c.max_steps if by_steps else int(round(self.budget()))
        bar = Progress(total, initial=self.step_count if by_steps else int(self.elapsed),
                       unit="step" if by_steps else "s", enabled=progress)
        t_last, last_ckpt, s0, e0 = time.monotonic(), self.elapsed, self.step_count, self.elapsed
        try:
            while not self.done():
                loss = self.step(self.progress())
                now = time.monotonic()
                self.elapsed += now - t_last
                t_last = now
                if self.step_count % 10 == 0 or self.done():
                    rate = (self.step_count - s0) / max(1e-9, self.elapsed - e0)
                    bar.update(self.step_count if by_steps else min(total, int(self.elapsed)),
                               f"step {self.step_count}, loss {loss:.4f}, {rate:.1f} steps/s")
                if checkpoint and self.elapsed - last_ckpt >= c.checkpoint_minutes * 60:
                    self.save_checkpoint(checkpoint)
                    last_ckpt = self.elapsed
        finally:
            bar.close()


# --------------------------------------------------------------------------- model folder
def staging_dir(out: Path) -> Path:
    """The sibling folder a run writes its checkpoints and its new model into, before it replaces `out`."""
    return out.parent / f".{out.name}.training"


def write_model_dir(out: Path, trainer: Trainer, calibrate: bool = True) -> dict:
    """Export the EMA network and replace the folder `out` as a whole with model.onnx, manifest.json,
    clip.bvh and clip.f32: they are written into staging_dir(out) (beside the run's checkpoint.pt,
    when it is there), every other entry of `out` is linked in, and the staging folder is swapped
    in for `out` (trainer.io_utils.swap_in), so a kill at any moment leaves either the old model
    or the new one. Then the folder is registered in web/public/models/index.json when it is there.
    calibrate: choose sampling.smoothing for this model and clip (trainer.learn.calibrate; a few
    seconds of sampling); False writes DEFAULT_SMOOTHING."""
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

        calibrate_manifest(manifest, OnnxNet(onnx_bytes), clip.motion)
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


# --------------------------------------------------------------------------- command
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
    from .manifest import site_path

    name = manifest["name"]
    lines = ["next:", "  watch variations in the browser: npm start, then open http://127.0.0.1:5173"]
    if site_path(out) is not None:
        lines.append(f"    and pick the model {name!r} (training listed it in web/public/models/index.json)")
    else:
        lines += [f"    and drop the files of {out} onto the page (model.onnx and manifest.json at least)",
                  f"    (or train with --out web/public/models/{name} and the app lists the model)"]
    lines.append(f"  write variations as BVH files: npm run trainer -- sample {out} --n 5 --out samples/{name}")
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


def share_budget(trainer: Trainer, started: float) -> tuple[float, str]:
    """Set the trainer's budget to what --minutes leaves once the time spent so far (loading) and
    the calibration's estimate are taken off; (that estimate, one line saying so)."""
    calib = trainer.calibration_seconds()
    spent = time.monotonic() - started
    total = trainer.cfg.minutes * 60
    train = max(0.0, total - trainer.elapsed - spent - calib)
    trainer.budget_s = trainer.elapsed + train
    return calib, (f"budget {total / 60:g} min for the whole run: loading took {spent:.0f} s, about {calib:.0f} s are "
                   f"kept for calibrating the export, {train / 60:.1f} min are left for training")


def _train(args: argparse.Namespace, out: Path, staging: Path, started: float) -> int:
    from .model import count_parameters, receptive_field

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
    from .calibrate import describe

    if calibrate:
        print(describe(manifest["training"]["smoothing_calibration"]))
    else:
        print(f"output smoothing: the default sigma {DEFAULT_SMOOTHING:g}, not calibrated: --minutes left "
              f"{max(0.0, left):.0f} s of the {calib:.0f} s it takes (python -m trainer calibrate {out} does it later)")
    print(f"wrote {out}/model.onnx, manifest.json, clip.bvh, clip.f32 after {trainer.step_count} steps "
          f"({trainer.elapsed / 60:.1f} min), final loss {trainer.last_loss:.4f}")
    print(next_steps(out, manifest))
    return 130 if interrupted else 0

"""The training itself: the loss (Losses) and one run's network, EMA copy, optimiser and crop and
noise generator (Trainer), trained on a Clip (trainer.learn.clip) until the time budget or cfg.max_steps.

Steps: the x0-predicting Denoiser learns on random temporal crops (B, C, L) of the normalised
features (Adam, warm-up then cosine decay, EMA, gradient clipping); Trainer.save_checkpoint writes
the run's state atomically (CHECKPOINT, beside the model: trainer.learn.model_folder). The same seed
and max_steps give the same weights; a run bounded only by time is not bit-reproducible, because
its learning-rate schedule follows the clock. The train command is trainer.cli.cmd_train.
"""
from __future__ import annotations

import io
import math
import os
import secrets
import time
from pathlib import Path

import numpy as np

from .clip import Clip, crop_length, tempo_versions
from .config import TrainConfig
from ..errors import UserError
from ..motion.features import FORWARD0

CHECKPOINT = "checkpoint.pt"


# --------------------------------------------------------------------------- losses
ROOT_KINDS = ("root_height", "root_velocity", "yaw_rate")  # the channels TrainConfig.root_loss_weight weights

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
        w = np.ones(clip.spec.num_channels, dtype=np.float32)  # (C,) channel weights, mean 1
        for s in clip.spec.slices:
            if s.kind in ROOT_KINDS:
                w[s.offset:s.offset + s.size] = cfg.root_loss_weight
        self.channel_weight = None if cfg.root_loss_weight == 1 else torch.tensor(w / w.mean(), device=device)[None, :, None]

    def __call__(self, pred, x0, weight=None):
        """pred, x0: (B, C, L); weight: (B,) per-crop weight of the x0 term (None: 1)."""
        import torch.nn.functional as F

        se = self.squared(pred - x0)
        loss = se.mean() if weight is None else (se.mean(dim=(1, 2)) * weight).mean()
        parts = {"x0": loss}
        if self.cfg.velocity_loss:
            parts["velocity"] = self.squared(pred.diff(dim=2) - x0.diff(dim=2)).mean()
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

    def squared(self, d):
        """(B, C, L) -> (B, C, L): d squared, times the root channels' weight (TrainConfig.root_loss_weight)."""
        return d * d if self.channel_weight is None else self.channel_weight * d * d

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
        self.params, self.ema_params = list(self.net.parameters()), list(self.ema.parameters())
        # fused: one kernel for every parameter's update instead of a Python loop of small ops
        # (docs/benchmarks.md, "A cheaper training step"); the same update up to float rounding.
        self.opt = torch.optim.AdamW(self.params, lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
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
        self.run_losses: list[float] = []  # every step's loss of this run (fit), for trainer.learn.convergence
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
            torch.nn.utils.clip_grad_norm_(self.params, self.cfg.grad_clip, foreach=True)
        self.opt.step()
        self.step_count += 1
        d = min(self.cfg.ema_decay, (1 + self.step_count) / (10 + self.step_count))
        with torch.no_grad():  # ema = d * ema + (1 - d) * net, all parameters at once
            torch._foreach_lerp_(self.ema_params, self.params, 1 - d)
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
        """About how long calibrating this model's smoothing, variety and step count takes: the
        network once on the calibration's batch at the clip's length, timed, times the network
        calls of the variety calibration (which chooses the smoothing per variety too) and of the
        step count's (at most, from pure noise)."""
        import torch

        from .calibrate import SAMPLES
        from .calibrate_variety import network_calls

        C, F = self.clip.z.shape
        x = torch.zeros(SAMPLES, C, F, device=self.device)
        t = torch.zeros(SAMPLES, device=self.device)
        t0 = time.monotonic()
        with torch.no_grad():
            self.ema.eval()(x, t)
        from .calibrate_steps import network_calls as step_calls

        calls = network_calls(self.diffusion.T) + step_calls(self.diffusion.T)
        return calls * (time.monotonic() - t0)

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
                self.run_losses.append(loss)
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

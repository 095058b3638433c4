"""TrainConfig: every knob of training one denoiser on one clip, with its default.

The whole dataclass is saved in every checkpoint and in manifest.training.config, so a model
folder says exactly how it was made. `add_config_arguments` turns every field into a command
line flag (--crop-frames 96, --no-ema ...), so the train command never lists them twice.
"""
from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass


@dataclass
class TrainConfig:
    # --- features (trainer.motion.features.make_spec) ---
    representation: str = "6d"        # joint rotations as "6d" | "quaternion" | "euler"
    root_encoding: str = "heading"    # root motion relative to its heading ("heading") or world axes ("world")
    up_axis: int | None = None        # 1 = Y-up, 2 = Z-up, None = detect from the clip
    contacts: bool = False            # add foot-contact channels (needed by the contact loss)
    fps: float = 30.0                 # clips above this rate are resampled down to it; slower clips keep theirs
    # --- data ---
    crop_frames: int = 0              # training crop length, frames; 0 = auto: 1.5 receptive fields (>= 64), at most the clip
    crop_sampling: str = "even"       # "even": crop starts weighted so every frame is seen about as often (trainer.learn.crops);
                                      # "uniform": uniform starts, which show the clip's ends ~1/80 as often as its middle
    tempo: float = 0.0                # tempo augmentation: crops also come from the clip played at 5 speeds in
                                      # [1 / (1 + tempo), 1 + tempo] (trainer.learn.tempo); 0 = the clip's speed only
    std_floor: float = 0.01           # per-channel std floor, as a fraction of the largest std of the same slice kind
    # --- optimisation ---
    batch: int = 12                   # crops per step (64 costs 3x the CPU time per step for no gain per second)
    lr: float = 2e-3                  # Adam learning rate at the start
    lr_final: float = 0.05            # cosine decay to lr * lr_final over the run (by wall time, or max_steps)
    warmup_steps: int = 100           # linear learning-rate warm-up
    weight_decay: float = 0.0         # AdamW weight decay
    ema_decay: float = 0.995          # EMA of the weights, used for sampling and export (0 = no EMA)
    grad_clip: float = 1.0            # clip the global gradient norm to this (0 = off)
    # --- network (trainer.learn.model.Denoiser) ---
    depth: int = 6                    # ConvNeXt blocks
    width: int = 96                   # channels inside the network
    kernel: int = 0                   # depthwise kernel over time, frames (odd); 0 = auto from rf_fraction
    rf_fraction: float = 0.0          # auto kernel: receptive field depth * (kernel - 1) + 1 nearest this share of
                                      # the clip; 0 = from how much the clip repeats itself (trainer.motion.repetition:
                                      # a crab dance gets 0.22, a kick standing between kicks 0.04)
    rf_scale: float = 1.0             # multiplies that share (the evaluation's half / double receptive field)
    temporal_blocks: int = 0          # blocks (the first ones) that convolve over time; the rest use kernel 1, so a
                                      # receptive field under 2 * depth + 1 frames keeps the depth (0 = all blocks)
    expansion: int = 2                # pointwise MLP hidden size = expansion * width
    time_dim: int = 64                # sinusoidal timestep embedding size
    activation: str = "silu"          # "silu" | "gelu" (exact, erf) | "gelu_tanh"; silu is the fastest in the browser
    drop_path: float = -1.0           # stochastic depth: while training, each block's residual branch is dropped
                                      # for a crop with this probability (0 = off; sampling always uses every block);
                                      # -1 = auto from the clip's length in receptive fields (trainer.learn.model.drop_path_for:
                                      # 0 up to 7 of them, so the crab and the walk get 0, the chicken 0.25, the kick 0.62)
    skip: bool = False                # True: x0 = sqrt(ab) x_t + sqrt(1 - ab) F(x_t, t) (see trainer.learn.model); False: x0 = F
    # --- diffusion (trainer.learn.diffusion.Diffusion) ---
    schedule: str = "cosine"          # "cosine" | "linear"
    timesteps: int = 1000             # T
    # --- losses: x0 MSE always, the rest behind flags (weights; 0 = off) ---
    loss_weight_cap: float = 1.0      # x0 MSE at step t weighted by min(1 / (1 - ab_t), cap): 1 = plain x0 loss,
                                      # large = the loss of F itself (v-prediction), which favours low noise
    velocity_loss: float = 1.0        # MSE of frame-to-frame differences of x0 (crab, 10 min: jitter 1.44 -> 1.32)
    fk_loss: float = 0.0              # MSE of FK joint positions (normalised by rest size)
    contact_loss: float = 0.0         # foot sliding while the contact channel says "on the ground"
    # --- run ---
    minutes: float = 10.0             # wall-clock budget of the training loop
    max_steps: int = 0                # stop after this many steps (0 = only the time budget)
    seed: int = 0                     # seeds crops, noise, timesteps and initial weights
    device: str = "auto"              # "auto" (CUDA when available) | "cpu" | "cuda"
    threads: int = 1                  # torch CPU threads (0 = torch's default). 1: on the shared 2-core machine two
                                      # threads spin-wait against other processes (measured 0.16 vs 1.37 steps/s)
    checkpoint_minutes: float = 3.0   # write DIR/checkpoint.pt this often (and at the end)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_json(d: dict) -> "TrainConfig":
        names = {f.name for f in dataclasses.fields(TrainConfig)}
        d = {"activation": "gelu", "crop_sampling": "uniform", "drop_path": 0.0, **d}  # what configs saved before these fields used
        return TrainConfig(**{k: v for k, v in d.items() if k in names})

    def resolved(self, clip_frames: int, repetition: float | None = None) -> "TrainConfig":
        """A copy with the automatic choices made for a clip of `clip_frames` frames that repeats
        itself `repetition` (trainer.motion.repetition.repetition, [0, 1]): rf_fraction 0 ->
        rf_fraction_for(repetition); kernel 0 -> the odd kernel (>= 3) whose receptive field is
        nearest rf_scale * rf_fraction * clip_frames (a config with a kernel keeps it); then
        drop_path -1 -> trainer.learn.model.drop_path_for(clip_frames, that receptive field)."""
        cfg = dataclasses.replace(self)
        if not cfg.kernel:
            frac = cfg.rf_fraction
            if frac == 0:
                if repetition is None:
                    raise ValueError("rf_fraction 0 (auto) needs the clip's repetition")
                from ..motion.repetition import rf_fraction_for

                frac = rf_fraction_for(repetition)
            target = cfg.rf_scale * frac * clip_frames
            k = 1 + 2 * max(1, round((target - 1) / cfg.temporal_block_count() / 2))
            cfg = dataclasses.replace(cfg, rf_fraction=frac, kernel=int(k))
        if cfg.drop_path < 0:
            from .model import drop_path_for, receptive_field

            cfg = dataclasses.replace(cfg, drop_path=drop_path_for(clip_frames, receptive_field(cfg)))
        return cfg

    def temporal_block_count(self) -> int:
        """How many blocks (the first ones) convolve over time with the kernel; the rest use kernel 1."""
        return self.temporal_blocks if 0 < self.temporal_blocks < self.depth else self.depth

    def validate(self) -> None:
        """UserError naming the field when a value is out of range."""
        from ..errors import UserError

        checks = [
            (self.representation in ("6d", "quaternion", "euler"), "representation", "6d, quaternion or euler"),
            (self.root_encoding in ("heading", "world"), "root_encoding", "heading or world"),
            (self.up_axis in (None, 1, 2), "up_axis", "1 (Y-up) or 2 (Z-up)"),
            (self.schedule in ("cosine", "linear"), "schedule", "cosine or linear"),
            (self.activation in ("silu", "gelu", "gelu_tanh"), "activation", "silu, gelu or gelu_tanh"),
            (self.crop_sampling in ("even", "uniform"), "crop_sampling", "even or uniform"),
            (self.kernel == 0 or self.kernel % 2 == 1, "kernel", "0 (auto) or an odd number of frames >= 1"),
            (0 <= self.rf_fraction <= 1, "rf_fraction", "0 (auto) or in (0, 1]"),
            (self.rf_scale > 0, "rf_scale", "> 0"),
            (0 <= self.tempo <= 1, "tempo", "in [0, 1] (0 = off)"),
            (self.drop_path == -1 or 0 <= self.drop_path < 1, "drop_path", "-1 (auto) or in [0, 1) (0 = off)"),
            (self.temporal_blocks >= 0, "temporal_blocks", ">= 0 (0 = all blocks)"),
            (self.depth >= 1 and self.width >= 4 and self.width % 4 == 0, "depth/width", "depth >= 1, width a multiple of 4"),
            (self.batch >= 1 and self.lr > 0, "batch/lr", "batch >= 1 and lr > 0"),
            (0 <= self.ema_decay < 1, "ema_decay", "in [0, 1)"),
            (self.fps > 0 and self.timesteps >= 2, "fps/timesteps", "fps > 0, timesteps >= 2"),
            (self.device in ("auto", "cpu", "cuda"), "device", "auto, cpu or cuda"),
            (self.contact_loss == 0 or self.contacts, "contact_loss", "used only with --contacts"),
        ]
        for ok, name, expected in checks:
            if not ok:
                raise UserError(f"config {name}: expected {expected}")


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per TrainConfig field (--crop-frames N; booleans as --contacts / --no-contacts)."""
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            parser.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None)
        elif f.name == "up_axis":
            parser.add_argument(flag, dest=f.name, type=int, choices=[1, 2], default=None)
        else:
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            parser.add_argument(flag, dest=f.name, type=kind, default=None, metavar=f.name.upper())


def config_from_args(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """The flags given on the command line over `base` (default: TrainConfig())."""
    cfg = dataclasses.replace(base or TrainConfig())
    for f in dataclasses.fields(TrainConfig):
        v = getattr(args, f.name, None)
        if v is not None:
            setattr(cfg, f.name, v)
    return cfg

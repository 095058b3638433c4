"""TrainConfig: every knob of training one denoiser on one clip, with its default.

The whole dataclass is saved in every checkpoint and in manifest.training.config, so a model
folder says exactly how it was made. `add_config_arguments` turns every field into a command
line flag (--crop-frames 96, --contacts / --no-contacts ...) with its help and default, so the
train command never lists them twice.
"""
from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass


def _knob(group: str):
    """A field maker for one group of TrainConfig: knob(default, help, shown=None), where help is the
    flag's one-line description and shown, when given, is how --help writes the default."""
    def knob(default, help: str, shown: str | None = None):
        return dataclasses.field(default=default, metadata={"group": group, "help": help, "shown": shown})
    return knob


# argument group of train --help -> its title and description
GROUPS = {
    "features": ("features", "how the clip is encoded (trainer.motion.features)"),
    "model": ("model", "the denoiser (trainer.learn.model) and its diffusion (trainer.learn.diffusion)"),
    "training": ("training", "crops, optimiser and losses"),
    "run": ("run", "budget, seed and device"),
}
_features, _model, _training, _run = (_knob(g) for g in GROUPS)


@dataclass
class TrainConfig:
    # --- features (trainer.motion.features.make_spec) ---
    representation: str = _features("6d", "joint rotations as 6d, quaternion or euler")
    root_encoding: str = _features("heading", "root motion relative to its heading (heading) or to the world axes "
                                              "(world)")
    up_axis: int | None = _features(None, "1 = Y-up, 2 = Z-up", shown="detected from the clip")
    contacts: bool = _features(False, "add foot-contact channels (the contact loss needs them)")
    fps: float = _features(30.0, "clips faster than this are resampled down to it; slower clips keep their rate")
    # --- data ---
    crop_frames: int = _training(0, "training crop length in frames; 0 = 1.5 receptive fields (at least 64), "
                                    "at most the clip")
    crop_sampling: str = _training("even", "even: crop starts weighted so that every frame is seen about as often "
                                           "(trainer.learn.crops); uniform: uniform starts, which rarely show the clip's ends")
    tempo: float = _training(0.0, "tempo augmentation: crops also come from the clip played at 5 speeds in "
                                  "[1 / (1 + TEMPO), 1 + TEMPO] (trainer.learn.tempo); 0 = off")
    std_floor: float = _training(0.01, "per-channel std floor, as a fraction of the largest std of the same slice kind")
    # --- optimisation ---
    batch: int = _training(12, "crops per step (larger batches cost CPU time for no gain per second: "
                               "docs/quality.md, The first round)")
    lr: float = _training(2e-3, "AdamW learning rate at the start")
    lr_final: float = _training(0.05, "cosine decay to LR * LR_FINAL over the run (by wall time, or over --max-steps)")
    warmup_steps: int = _training(100, "steps of linear learning-rate warm-up")
    weight_decay: float = _training(0.0, "AdamW weight decay")
    ema_decay: float = _training(0.995, "moving average of the weights, used for sampling and export (0 = no average)")
    grad_clip: float = _training(1.0, "clip the global gradient norm to this (0 = off)")
    # --- network (trainer.learn.model.Denoiser) ---
    depth: int = _model(6, "ConvNeXt blocks")
    width: int = _model(96, "channels inside the network (a multiple of 4)")
    kernel: int = _model(0, "depthwise kernel over time in frames (odd); 0 = chosen from --rf-fraction")
    # the receptive field is depth * (kernel - 1) + 1; the automatic share comes from trainer.motion.repetition
    # (a crab dance gets 0.22, a kick standing between kicks 0.04)
    rf_fraction: float = _model(0.0, "automatic kernel: the receptive field nearest this share of the clip; "
                                     "0 = from how much the clip repeats itself")
    rf_scale: float = _model(1.0, "multiplies that share (the evaluation's half / double receptive field)")
    # with fewer temporal blocks, a receptive field under 2 * depth + 1 frames keeps the depth
    temporal_blocks: int = _model(0, "blocks (the first ones) that convolve over time, the rest use kernel 1; 0 = all")
    expansion: int = _model(2, "pointwise MLP hidden size = EXPANSION * WIDTH")
    time_dim: int = _model(64, "size of the sinusoidal timestep embedding")
    activation: str = _model("silu", "silu, gelu (exact, erf) or gelu_tanh; silu is the fastest in the browser")
    # sampling always uses every block; the automatic value is trainer.learn.model.drop_path_for: 0 up to 7
    # receptive fields, so the crab and the walk get 0, the chicken 0.25, the kick 0.62
    drop_path: float = _model(-1.0, "while training, drop each block's residual branch for a crop with this "
                                    "probability (0 = off); -1 = from the clip's length in receptive fields")
    skip: bool = _model(False, "predict x0 = sqrt(ab) x_t + sqrt(1 - ab) F(x_t, t) instead of x0 = F "
                               "(trainer.learn.model)")
    # --- diffusion (trainer.learn.diffusion.Diffusion) ---
    schedule: str = _model("cosine", "noise schedule: cosine or linear")
    timesteps: int = _model(1000, "diffusion steps T")
    # --- losses: x0 MSE always, the rest behind flags (weights; 0 = off) ---
    loss_weight_cap: float = _training(1.0, "x0 MSE at step t weighted by min(1 / (1 - ab_t), LOSS_WEIGHT_CAP): 1 = plain x0 loss, "
                                            "large = the loss of F itself (v-prediction), which favours low noise")
    root_loss_weight: float = _training(1.0, "the x0 and velocity MSE of the root's height, velocity and yaw-rate channels "
                                             "weighted this many times a joint's (1 = every channel alike)")
    velocity_loss: float = _training(1.0, "weight of the MSE of frame-to-frame differences of x0 (0 = off)")
    fk_loss: float = _training(0.0, "weight of the MSE of FK joint positions, in rest sizes (0 = off)")
    contact_loss: float = _training(0.0, "weight of foot sliding while the contact channel says on the ground "
                                         "(needs --contacts; 0 = off)")
    # --- run ---
    minutes: float = _run(10.0, "wall-clock budget of the whole run (loading, training, calibration, export); "
                                "the training in total across --resume")
    max_steps: int = _run(0, "stop after this many steps (0 = only the time budget)")
    seed: int = _run(0, "seeds crops, noise, timesteps and initial weights")
    device: str = _run("auto", "auto (CUDA when available), cpu or cuda")
    threads: int = _run(1, "torch CPU threads (0 = torch's default; why 1: docs/benchmarks.md, \"Python (trainer): notes\")")
    checkpoint_minutes: float = _run(3.0, "write OUT/checkpoint.pt this often (and at the end)")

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
        from .manifest import schema_limit

        most_t = schema_limit("diffusion", "timesteps", "maximum")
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
            (self.fps > 0 and 2 <= self.timesteps <= most_t, "fps/timesteps",
             f"fps > 0, timesteps from 2 to {most_t} (the manifest schema's maximum)"),
            (self.device in ("auto", "cpu", "cuda"), "device", "auto, cpu or cuda"),
            (self.contact_loss == 0 or self.contacts, "contact_loss", "used only with --contacts"),
        ]
        for ok, name, expected in checks:
            if not ok:
                raise UserError(f"config {name}: expected {expected}")


def shown_default(f: dataclasses.Field) -> str:
    """How --help writes a field's default: its `shown` text, on / off for a boolean, else the value."""
    if f.metadata.get("shown"):
        return f.metadata["shown"]
    if isinstance(f.default, bool):
        return "on" if f.default else "off"
    return f"{f.default:g}" if isinstance(f.default, float) else str(f.default)


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per TrainConfig field (--crop-frames N; booleans as --contacts / --no-contacts), in
    the argument groups of GROUPS, each with its help and its default. The parsed value is None
    when the flag is not given, so that config_from_args and --resume can tell what was."""
    groups = {name: parser.add_argument_group(title, desc) for name, (title, desc) in GROUPS.items()}
    for f in dataclasses.fields(TrainConfig):
        group = groups[f.metadata["group"]]
        flag = "--" + f.name.replace("_", "-")
        help_ = f"{f.metadata['help']} (default: {shown_default(f)})".replace("%", "%%")
        if f.type in ("bool", bool):
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_)
        elif f.name == "up_axis":
            group.add_argument(flag, dest=f.name, type=int, choices=[1, 2], default=None, help=help_)
        else:
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            group.add_argument(flag, dest=f.name, type=kind, default=None, metavar=f.name.upper(), help=help_)


def config_from_args(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """The flags given on the command line over `base` (default: TrainConfig())."""
    cfg = dataclasses.replace(base or TrainConfig())
    for f in dataclasses.fields(TrainConfig):
        v = getattr(args, f.name, None)
        if v is not None:
            setattr(cfg, f.name, v)
    return cfg

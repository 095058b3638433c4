"""The training clip: read a BVH file, resample it to the training frame rate, encode and
normalise its features, and refuse (UserError, writing nothing) a clip the trainer cannot train on.

    load_clip(path, cfg) -> Clip   x: (C, F) float64 raw features (trainer.motion.features),
                                   z: (C, F) float32 normalised per channel, mean/std: (C,);
                                   F frames at cfg.fps (faster clips are resampled down)

The size caps (MAX_*) are the manifest schema's maximums: frames at the training frame rate,
joints, seconds per frame, receptive field in frames. crop_length and tempo_versions give what
training crops are cut from: a length in frames and the (C, F_s) float32 feature arrays.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import numpy as np

from .config import TrainConfig
from ..errors import UserError
from ..motion.features import FeatureSpec, encode, make_spec
from ..motion.motion import Motion
from .manifest import schema_limit

# What one run trains on at most (docs/reliability.md, measured): a step of the default network costs
# about 1 s on a CPU core at either cap, so 10 minutes still make some 600 steps; beyond them a run
# is hours, not minutes, and the clip is refused in one line before any work.
# The values are the manifest schema's maximums, so that every model the trainer writes passes it.
MAX_CLIP_FRAMES = schema_limit("training", "clip_frames", "maximum")  # 2000, at the training frame rate
MAX_JOINTS = schema_limit("$defs/skeleton", "names", "maxItems")  # 1000
MAX_FRAME_TIME = schema_limit("frame_time", "maximum")  # 10 s per frame (0.1 fps)
MAX_RECEPTIVE_FIELD = schema_limit("model", "receptive_field", "maximum")  # 4096 frames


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

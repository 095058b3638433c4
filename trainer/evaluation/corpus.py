"""The evaluation's clips and the peer's outputs for them.

broad_set(root) is every clip of the shared corpus (../shared/bvh) that a user could train on:
the trainer loads it, it has a skeleton (two joints or more), it is at least MIN_SECONDS long at
the training frame rate, its frame rate is a real one, and it moves. The other files are listed with the reason they are left
out, so the evaluation's document says what it did not score.

peer_samples(clip, factor) reads GenMM's outputs for a clip (../shared/peers/genmm/<stem>/ at the
clip's length, genmm-2x/ at twice it; ../shared/peers/README.md says how they were made), which
`evaluate` scores with the same metrics as Herd's samples.
"""
from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..learn.config import TrainConfig
from ..motion.bvh import read_bvh
from ..motion.motion import Motion

CORPUS = Path("../shared/bvh")
PEERS = Path("../shared/peers")
# Shorter than this is too short to train on and to score: the metrics compare 30-frame (1 s)
# windows, and a 1.3 s clip has 10 of them. The shortest clip kept, walk-cycle.bvh, is 1.75 s.
MIN_SECONDS = 1.3
# A clip whose joints move less than this (rest sizes, RMS about their mean over time) is a still
# pose; the elephant idle1.bvh, which only breathes and shifts its weight, moves 0.009.
MIN_MOTION = 0.002
# A frame rate below this is a header that is not a real rate (traj-example.bvh says Frame Time: 1
# for a walk): the metrics resample to 30 fps, so its 600 frames would become 18,000.
MIN_FPS = 5.0


@dataclasses.dataclass
class ClipCheck:
    path: str
    trainable: bool
    why: str  # "1.75 s at 24 fps, 19 joints" or the reason it is left out


def check_clip(path: Path, cfg: TrainConfig | None = None) -> ClipCheck:
    """Whether the clip at `path` belongs in the broad set, and why (see the module comment)."""
    from ..learn.clip import load_clip
    from ..motion.metrics import metric_positions

    cfg = cfg or TrainConfig()
    try:
        clip = load_clip(str(path), cfg)
    except UserError as e:
        return ClipCheck(str(path), False, f"the trainer refuses it: {str(e).split(': ', 1)[-1]}")
    m = clip.motion
    seconds = m.num_frames * m.frame_time
    what = f"{seconds:.2f} s at {1 / m.frame_time:g} fps, {m.skeleton.num_joints} joints"
    if 1 / m.frame_time < MIN_FPS:
        return ClipCheck(str(path), False, f"{what}: {1 / m.frame_time:g} fps is not a real animation rate (Frame Time {m.frame_time:g} s)")
    if m.skeleton.num_joints < 2:
        return ClipCheck(str(path), False, f"{what}: one joint, no skeleton to animate")
    if seconds < MIN_SECONDS:
        return ClipCheck(str(path), False, f"{what}: shorter than {MIN_SECONDS} s")
    pos = metric_positions(m)
    moving = float(np.sqrt(((pos - pos.mean(axis=0)) ** 2).sum(axis=-1).mean()))
    if moving < MIN_MOTION:
        return ClipCheck(str(path), False, f"{what}: it does not move ({moving:.4f} rest sizes)")
    return ClipCheck(str(path), True, what)


def survey(root: Path = CORPUS) -> list[ClipCheck]:
    """Every .bvh under root, in path order, checked."""
    return [check_clip(p) for p in sorted(root.rglob("*.bvh"))]


def broad_set(root: Path = CORPUS) -> list[str]:
    """The paths of the trainable clips under root (see the module comment)."""
    return [c.path for c in survey(root) if c.trainable]


def peer_files(clip: str, factor: int, peers: Path | None = None, peer: str = "genmm") -> list[Path]:
    """GenMM's output files for the clip at `factor` x its length, seed order ([] when there are none).
    peers: the peers folder (default PEERS)."""
    folder = (peers or PEERS) / (peer if factor == 1 else f"{peer}-{factor}x") / Path(clip).stem
    return sorted(folder.glob("seed*.bvh"), key=lambda p: int(p.stem[4:]) if p.stem[4:].isdigit() else 0)


def peer_key(clip: str, factors: tuple[int, ...], peers: Path | None = None) -> str:
    """Hash of the peer files a score reads (names and bytes), so new peer outputs rescore."""
    h = hashlib.sha256()
    for f in factors:
        for p in peer_files(clip, f, peers):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def peer_samples(clip: str, factor: int, peers: Path | None = None) -> list[Motion]:
    """GenMM's outputs for the clip at factor x its length, as Motions on the clip's skeleton."""
    files = peer_files(clip, factor, peers)
    if not files:
        raise UserError(f"{peers or PEERS}: no GenMM outputs for {Path(clip).stem} at {factor}x")
    return [read_bvh(str(p)) for p in files]

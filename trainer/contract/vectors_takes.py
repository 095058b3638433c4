"""Golden vectors of the best of several takes for the web side: shared/vectors/takes.json.

The reference clip is foot locking's synthetic creature walking (trainer/contract/vectors_footlock.py,
60 frames at 30 fps). The takes: the clip itself (coverage 1); the same walk at 24 fps, turned 90
degrees and started elsewhere (the windows are aligned, so it covers it too, through resampling);
the clip's second half (covers part of it); the creature stepping in place (a different motion);
one 20 frames long (too short for a 1-s window: -1). The file holds the creature's skeleton, every
motion's channels and frame time, each take's coverage (trainer.learn.takes.take_coverage), the
take's novelty (trainer.learn.takes.take_novelty: global diversity, the patched nearest neighbour),
GANimator's patched nearest neighbour on a small cost table, the contenders and the kept take for
a (takes, n) coverage and novelty table, and take_seed for a few seeds.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_json
from ..learn.takes import NEAR, TAKES, contenders, kept_takes, take_coverage, take_novelty, take_seed
from ..motion.metrics import patched_nn
from ..motion.motion import Motion, from_local_transforms, local_transforms
from ..motion.resample import resample
from .vectors_footlock import _r, creature_motion


def turned(motion: Motion, yaw_deg: float, shift: tuple[float, float, float]) -> Motion:
    """The motion turned about +Y (up) by yaw_deg and moved by shift: the root's translation and
    rotation turned, every other joint as it was."""
    a = np.radians(yaw_deg)
    R = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    trans, rots = local_transforms(motion)
    trans, rots = trans.copy(), rots.copy()
    trans[:, 0] = trans[:, 0] @ R.T + np.asarray(shift)
    rots[:, 0] = R @ rots[:, 0]
    return from_local_transforms(motion.skeleton, trans, rots, motion.frame_time)


def takes_vectors() -> dict:
    ref = creature_motion(True, frames=60)
    step = creature_motion(False, frames=60)
    half = Motion(skeleton=ref.skeleton, data=ref.data[30:].copy(), frame_time=ref.frame_time)
    short = Motion(skeleton=ref.skeleton, data=ref.data[:20].copy(), frame_time=ref.frame_time)
    takes = [ref, resample(turned(ref, 90.0, (40.0, 0.0, -25.0)), 24.0), half, step, short]
    cover = take_coverage(ref, takes, 1)
    novelty = take_novelty(ref, takes, 1)
    # motions: a tie on novelty; none scorable; the best covering take not the most novel; the only contender;
    # the most novel take (0.8) below 0.85 x the best (1.0)
    table = np.array([[0.2, -1.0, 0.5, 0.5, 0.9], [0.7, -1.0, 0.5, 0.1, 1.0], [0.7, -1.0, 0.43, 0.9, 0.8]])
    table_novelty = np.array([[0.9, -1.0, 0.01, 0.02, 0.09], [0.03, -1.0, 0.02, 0.05, 0.01], [0.03, -1.0, 0.05, 0.01, 0.2]])
    cost = np.random.default_rng(7).random((40, 35))
    cost[5:25, 10:30] *= 0.1  # a cheap stretch for the cut to find
    cost = np.array(_r(cost))  # the value is the written table's
    seeds = [0, 1, 42, 101, 4294967295]
    return {
        "skeleton": ref.skeleton.to_json(), "up_axis": 1, "takes_default": TAKES,
        "reference": {"frame_time": ref.frame_time, "channels": _r(ref.data)},
        "takes": [{"frame_time": m.frame_time, "channels": _r(m.data)} for m in takes],
        "coverage": _r(cover),
        "novelty": _r(novelty), "near": NEAR,
        "patched_nn": {"cost": cost.tolist(), "tmin": 8, "value": patched_nn(cost, 8)},
        "table": table.tolist(), "table_novelty": table_novelty.tolist(),
        "contenders": contenders(table).tolist(), "kept": kept_takes(table, table_novelty).tolist(),
        "take_seed": [{"seed": s, "seeds": [take_seed(s, j) for j in range(4)]} for s in seeds],
    }


def write(out_dir: Path) -> list[Path]:
    path = Path(out_dir) / "takes.json"
    atomic_write_json(path, takes_vectors(), indent=None)
    return [path]

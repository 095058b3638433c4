"""Shared fixtures: the real BVH corpus in ../shared/bvh (beside the repository; never copied in).

Tests that need a corpus file skip, with the reason, when the corpus is absent. Parsed files are
cached for the whole session, so the many tests that read the same clip parse it once.
"""
from __future__ import annotations

import functools
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CORPUS = REPO.parent / "shared" / "bvh"

# Every file of /work/shared/bvh/README.md: name -> (joints, End Sites, frames, fps as in the table).
CORPUS_FILES = {
    "ganimator/Crab-dance-long.bvh": (56, 11, 384, 30),
    "ganimator/idle1.bvh": (40, 11, 201, 30),
    "Anytop/Chicken_IdlePecking.bvh": (41, 13, 201, 30),
    "Anytop/Chicken_TPOSE.bvh": (41, 13, 3, 30),
    "ganimator/Gangnam-Style.bvh": (67, 15, 742, 60),
    "ganimator/normal.bvh": (31, 7, 360, 120),
    "ganimator/08_01_trimmed.bvh": (43, 14, 268, 120),
    "ganimator/walking.bvh": (65, 13, 31, 30),
    "Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh": (22, 5, 358, 30),
    "BVH-Examples/walk-cycle.bvh": (19, 5, 42, 24),
    "bvhio/example.bvh": (18, 5, 2, 30),
    "fairmotion/sinusoidal.bvh": (4, 0, 120, 60),
    "ManipNet/cup1.bvh": (1, 1, 4000, 120),
    "ganimator/traj-example.bvh": (24, 5, 600, 1),
    "bvh-python/test_freebvh.bvh": (55, 15, 69, 30),
    "AnimatedDrawings/zombie.bvh": (27, 7, 779, 30),
}
CORPUS_NAMES = sorted(CORPUS_FILES)


def corpus_path(name: str) -> Path:
    """The corpus file's path; skips the calling test when it is not there."""
    p = CORPUS / name
    if not p.is_file():
        pytest.skip(f"BVH corpus file {p} is absent (the corpus lives in ../shared/bvh beside the repository)")
    return p


@functools.lru_cache(maxsize=None)
def _read(name: str):
    from trainer.motion.bvh import read_bvh

    return read_bvh(CORPUS / name)


def corpus_motion(name: str):
    """The parsed corpus file (cached; callers must not modify it); skips when absent."""
    corpus_path(name)
    return _read(name)


def same_hierarchy(a, b) -> None:
    """Two Skeletons with exactly the same names, order, parents, offsets, channels, End Sites."""
    import numpy as np

    assert a.names == b.names
    assert a.parents.tolist() == b.parents.tolist()
    assert np.array_equal(a.offsets, b.offsets)
    assert a.channels == b.channels
    assert sorted(a.end_sites) == sorted(b.end_sites)
    for j in a.end_sites:
        assert np.array_equal(a.end_sites[j], b.end_sites[j]), a.names[j]


@pytest.fixture(scope="session")
def corpus_dir() -> Path:
    if not CORPUS.is_dir():
        pytest.skip(f"BVH corpus {CORPUS} is absent (expected ../shared/bvh beside the repository)")
    return CORPUS


WALKER_CFG = dict(width=16, depth=2, kernel=3, time_dim=16, batch=8, max_steps=30)  # walker_model's TrainConfig


@pytest.fixture(scope="module")
def walker_model(tmp_path_factory) -> Path:
    """A model folder of a tiny network (width 16, depth 2, 30 steps) trained on the project's own
    small walking motion (trainer.contract.vectors.small_motion), written as `train` writes one."""
    from trainer.contract.vectors import small_motion
    from trainer.learn.clip import load_clip
    from trainer.learn.config import TrainConfig
    from trainer.learn.model_folder import write_model_dir
    from trainer.learn.train import Trainer
    from trainer.motion.bvh import save_bvh

    cfg = TrainConfig(**WALKER_CFG)
    tmp = tmp_path_factory.mktemp("model")
    save_bvh(small_motion(60), tmp / "walker.bvh")
    tr = Trainer(cfg, load_clip(str(tmp / "walker.bvh"), cfg, 3))
    tr.fit(progress=False)
    write_model_dir(tmp / "walker", tr)
    return tmp / "walker"

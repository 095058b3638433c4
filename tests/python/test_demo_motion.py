"""The procedural spider (trainer/motion/demo_motion.py): structure, determinism and the gait's physics,
all checked on the BVH text as written and parsed back."""
from __future__ import annotations

import numpy as np
import pytest

from trainer.__main__ import main
from trainer.motion.bvh import parse_bvh, read_bvh, write_bvh
from trainer.motion.demo_motion import LEGS, SEGMENTS, generate_spider, make_spider
from trainer.errors import UserError
from trainer.motion.fk import end_site_positions, fk
from trainer.motion.motion import local_transforms

FPS = 30


def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best


class Clip:
    """A generated clip parsed back from its BVH text, with FK done once."""

    def __init__(self, seconds: float, seed: int):
        gen = generate_spider(seconds, FPS, seed)
        self.contacts, self.segments = gen.contacts, gen.segments
        self.motion = parse_bvh(write_bvh(gen.motion), "spider.bvh")
        skel = self.motion.skeleton
        trans, rots = local_transforms(self.motion)
        self.pos, self.glob = fk(skel.parents, trans, rots)
        ends = end_site_positions(skel, self.pos, self.glob)
        ep, _ = skel.end_site_list()
        tarsus = [skel.names.index(leg + "Tarsus") for leg, *_ in LEGS]
        self.feet = ends[:, [list(ep).index(j) for j in tarsus]]  # (F, 8, 3), LEGS order
        self.points = np.concatenate([self.pos, ends], axis=1)  # every joint and End Site
        fwd = self.glob[:, 0] @ np.array([0.0, 0.0, 1.0])
        self.forward = fwd
        self.heading = np.degrees(np.unwrap(np.arctan2(fwd[:, 0], fwd[:, 2])))
        self.root_speed = np.linalg.norm(np.diff(self.pos[:, 0, [0, 2]], axis=0), axis=-1) * FPS  # cm/s


@pytest.fixture(scope="module")
def clip() -> Clip:
    return Clip(16.0, 0)


def test_hierarchy_as_designed(clip):
    skel = clip.motion.skeleton
    legs = [leg + seg for leg, *_ in LEGS for seg in SEGMENTS]
    assert skel.names == ["Root", "Thorax"] + legs + ["LPalp1", "LPalp2", "RPalp1", "RPalp2", "Abdomen"]
    assert skel.num_joints == 39
    assert skel.channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    assert all(c == ["Zrotation", "Xrotation", "Yrotation"] for c in skel.channels[1:])
    tips = {skel.names[j] for j in skel.end_sites}
    assert tips == {leg + "Tarsus" for leg, *_ in LEGS} | {"LPalp2", "RPalp2", "Abdomen"}
    for leg, *_ in LEGS:  # each leg is a chain Thorax -> Coxa -> Femur -> Tibia -> Tarsus
        chain = [skel.names.index(leg + s) for s in SEGMENTS]
        assert [skel.parents[j] for j in chain] == [1] + chain[:-1]


def test_size_in_centimetres(clip):
    # Legs span about 30 cm tip to tip while standing; the body stands a few cm above the ground.
    f0 = clip.feet[0]
    span = np.linalg.norm(f0[:, None] - f0[None], axis=-1).max()
    assert 22.0 < span < 40.0
    assert 3.0 < clip.pos[0, 0, 1] < 8.0


def test_duration_and_frame_time():
    m = make_spider()
    assert m.num_frames == 16 * FPS and m.frame_time == pytest.approx(1 / FPS)
    assert make_spider(seconds=10.0).num_frames == 300
    assert make_spider(seconds=20.0).num_frames == 600
    with pytest.raises(UserError, match="seconds"):
        make_spider(seconds=9.0)
    with pytest.raises(UserError, match="seed"):
        make_spider(seed=-1)


def test_deterministic_for_a_seed():
    a, b, c = make_spider(seed=3), make_spider(seed=3), make_spider(seed=4)
    assert np.array_equal(a.data, b.data)
    assert np.abs(a.data - c.data).max() > 1.0


@pytest.mark.parametrize("seconds,seed", [(16.0, 0), (10.0, 1), (20.0, 2)])
def test_feet_planted_in_stance(seconds, seed):
    clip = Clip(seconds, seed)
    step = np.linalg.norm(np.diff(clip.feet, axis=0), axis=-1)  # (F-1, 8) cm per frame
    held = clip.contacts[1:] & clip.contacts[:-1]
    assert held.mean() > 0.4  # most of the time most feet are down
    assert step[held].max() < 0.01  # no sliding while planted
    assert np.abs(clip.feet[..., 1][clip.contacts]).max() < 0.01  # on the ground
    assert clip.points[..., 1].min() > -0.01  # no joint or tip ever goes through it
    # Independently of the generator's bookkeeping: a tip touching the ground does not slide.
    low = (clip.feet[1:, :, 1] < 0.05) & (clip.feet[:-1, :, 1] < 0.05)
    assert step[low].max() < 0.05
    # Every leg spends time both in stance and in swing.
    assert np.all(clip.contacts.mean(axis=0) > 0.4) and np.all(clip.contacts.mean(axis=0) < 0.95)


def test_alternating_tetrapod(clip):
    # Walking frames where group L1 R2 L3 R4 is all up have group R1 L2 R3 L4 all down, and back.
    a, b = [0, 5, 2, 7], [4, 1, 6, 3]
    air = ~clip.contacts
    a_up, b_up = air[:, a].all(axis=1), air[:, b].all(axis=1)
    assert a_up.sum() > 30 and b_up.sum() > 30
    assert not clip.contacts[a_up][:, a].any() and clip.contacts[a_up][:, b].all()
    assert clip.contacts[b_up][:, a].all()


def test_every_leg_moves(clip):
    travel = np.linalg.norm(np.diff(clip.feet[:, :, [0, 2]], axis=0), axis=-1).sum(axis=0)
    assert np.all(travel > 60.0), travel
    net = np.linalg.norm(clip.feet[-1] - clip.feet[0], axis=-1)
    assert np.all(net > 20.0), net


def test_root_travels_and_turns_both_ways(clip):
    assert np.linalg.norm(clip.pos[-1, 0, [0, 2]] - clip.pos[0, 0, [0, 2]]) > 30.0
    h = clip.heading
    assert h.max() - h.min() > 90.0
    left = max(h[i] - h[: i + 1].min() for i in range(len(h)))  # largest turn to the left (+)
    right = max(h[: i + 1].max() - h[i] for i in range(len(h)))  # and to the right
    assert left > 45.0 and right > 45.0
    assert clip.root_speed.max() > 2.0 * np.median(clip.root_speed[clip.root_speed > 1.0])  # speed changes


def test_contains_a_pause(clip):
    # At least 1 s of a standing spider: the root barely moves and every foot is (nearly) down.
    still = clip.root_speed < 0.5
    down = (clip.feet[1:, :, 1] < 1.5).all(axis=1)
    assert _longest_run(still & down) >= 1.0 * FPS
    # ... that still breathes: the body moves a little.
    pause = next(s for s in clip.segments if s[0] == "pause")
    f0, f1 = int(pause[1] * FPS) + 10, int(pause[2] * FPS) - 10
    assert np.ptp(clip.pos[f0:f1, 0, 1]) > 0.05


def test_contains_a_rear_up(clip):
    front = clip.feet[:, [0, 4], 1]  # L1, R1 tip heights
    up = (front > 5.0).all(axis=1)
    assert _longest_run(up) >= 0.5 * FPS
    pitch = np.degrees(np.arcsin(clip.forward[:, 1]))  # nose up is positive
    assert np.median(pitch[up]) > 20.0
    # The front legs wave: their tips go up and down while raised.
    assert np.ptp(front[up], axis=0).min() > 1.0


def test_cli_writes_a_bvh(tmp_path, capsys):
    out = tmp_path / "spider.bvh"
    assert main(["demo-motion", str(out), "--seconds", "10", "--seed", "5"]) == 0
    m = read_bvh(out)
    assert m.num_frames == 300
    assert np.allclose(m.data, make_spider(10.0, seed=5).data, atol=1e-5)
    assert main(["demo-motion", str(tmp_path / "x.bvh"), "--seconds", "3"]) == 1
    assert "seconds" in capsys.readouterr().err

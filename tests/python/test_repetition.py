"""trainer.motion.repetition: how much a clip repeats itself, and the receptive field it picks."""
import numpy as np
import pytest

from test_metrics import make_walker, scaled
from trainer.motion.repetition import repetition, rf_fraction_for
from conftest import corpus_motion


def test_a_steady_walk_repeats_itself_and_a_one_off_gesture_does_not():
    walk = make_walker(frames=300, turn=0.3)  # 1.1 s steps: every half second recurs a step later
    assert repetition(walk) > 0.8
    one_off = make_walker(frames=300)
    t = np.arange(300) / 30.0
    one_off.data[:, 10] = 60 * t / t[-1] - 30.0 + 25 * t * np.sin(2 * np.pi * t * t / 4)  # a left leg that never repeats
    assert repetition(one_off) < repetition(walk) - 0.4


def test_units_and_frame_rate_do_not_matter():
    walk = make_walker(frames=240, seed=3)
    r = repetition(walk)
    assert repetition(scaled(walk, 100.0)) == pytest.approx(r)
    fast = make_walker(frames=960, fps=120.0, seed=3)  # the same walk sampled at 120 fps
    assert repetition(fast) == pytest.approx(r, abs=0.05)


def test_a_clip_too_short_for_two_windows_repeats_nothing():
    assert repetition(make_walker(frames=20)) == 0.0


def test_the_crab_repeats_less_than_the_kick():
    crab = repetition(corpus_motion("ganimator/Crab-dance-long.bvh"))
    kick = repetition(corpus_motion("Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh"))
    assert crab < 0.5 < kick
    assert rf_fraction_for(crab) > 2 * rf_fraction_for(kick)

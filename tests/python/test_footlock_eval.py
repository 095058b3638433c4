"""trainer/evaluation/footlock_eval.py and footlock_doc.py: the bars and the depth below the ground."""
import numpy as np

from trainer.contract.vectors_footlock import creature_motion
from trainer.evaluation.footlock_doc import misses
from trainer.evaluation.footlock_eval import penetration
from trainer.motion.motion import Motion

BEFORE = {"skate_ratio": 3.0, "coverage": 0.5, "global_diversity": 0.04, "jitter_ratio": 0.9, "penetration": 0.01}


def test_misses_names_each_bar_it_misses_and_none_when_all_are_met():
    ok = {**BEFORE, "skate_ratio": 1.1, "coverage": 0.485, "global_diversity": 0.039}
    assert misses(BEFORE, ok) == []
    bad = {"skate_ratio": 1.3, "coverage": 0.47, "global_diversity": 0.037, "jitter_ratio": 1.3, "penetration": 0.02}
    said = misses(BEFORE, bad)
    assert len(said) == 5 and said[0].startswith("skate 1.30") and "deeper" in said[-1]
    assert misses(BEFORE, {**ok, "skate_ratio": float("nan")}) == []  # a clip with no skate to measure


def test_penetration_is_the_depth_under_the_clips_lowest_point_in_rest_sizes():
    clip = creature_motion(False)
    assert penetration(clip, [clip], 1) == 0.0
    data = clip.data.copy()
    data[:, 1] -= 7.0  # the root, and so every point, 7 units lower
    lower = Motion(clip.skeleton, data, clip.frame_time)
    assert np.isclose(penetration(clip, [clip, lower], 1), 7.0 / clip.skeleton.rest_size())


def test_contact_drift_and_slide_sources_on_the_creature():
    """The stepping reference's feet stay (nearly) where they land, the walk's drift; what still
    slides once locked splits into shares that add up to 1, and only a leash shorter than the
    drift leaves any of it dragged."""
    from trainer.evaluation.footlock_eval import SOURCES, contact_drift, slide_sources
    from trainer.motion.contacts import find_feet
    from trainer.motion.fk import motion_positions
    from trainer.motion.footlock import foot_lock

    ref, walk = creature_motion(False), creature_motion(True)
    feet, _ = find_feet(ref.skeleton, motion_positions(ref), 1, ref.fps)
    still, drift = contact_drift(motion_positions(ref), feet, ref.fps), contact_drift(motion_positions(walk), feet, walk.fps)
    assert max(still) < 0.05 and np.median(drift) > 5 * max(still)
    for leash, dragged in [(100.0, False), (0.05, True)]:
        locked, _ = foot_lock(walk, ref, leash=leash)
        src = slide_sources(ref, [walk], [locked], feet, leash)
        assert set(src["shares"]) == set(SOURCES) and np.isclose(sum(src["shares"].values()), 1.0)
        assert (src["shares"]["dragged"] > 0.1) == dragged and src["contacts"] == len(drift)


def test_fast_on_ground_splits_the_standing_frames_by_speed():
    """The stepping reference's standing frames are slow; the walk's feet slide while down, faster
    than 4 c/s on some of its standing frames; the shares are shares, a motion against itself gives
    the same numbers twice, and the lift is a height in c."""
    from trainer.evaluation.footlock_eval import fast_on_ground

    ref, walk = creature_motion(False), creature_motion(True)
    same = fast_on_ground(ref, [ref], [ref], 1)
    assert same["clip"] == same["samples"] == same["locked"] and same["lift_clip"] == same["lift_samples"] > 0
    got = fast_on_ground(ref, [walk], [ref], 1)
    for part in ("clip", "samples", "locked"):
        assert 0.0 <= got[part]["fast_share"] <= 1.0 and got[part]["slow_speed"] >= 0.0
    assert got["samples"]["slow_speed"] > got["clip"]["slow_speed"]  # the walk's feet slide while down
    assert got["samples"]["fast_share"] > 0.1 > got["clip"]["fast_share"]  # and some of them fast
    assert got["samples"]["fast_skate_share"] > got["samples"]["fast_share"]  # the fast ones carry more of the sum


def test_groups_counts_the_issues_two_groups_and_names_each_clips_miss():
    from trainer.evaluation.footlock_doc import _groups

    after = {**BEFORE, "skate_ratio": 1.1, "coverage": 0.49}
    rows = [{"clip": "normal.bvh", "model": "runs/x/model", "legs": 2, "before": BEFORE,
             "after": {"0.5": {**after, "skate_ratio": 1.7}}},
            {"clip": "spider (bundled model)", "model": "web/public/models/spider", "legs": 8, "before": BEFORE,
             "after": {"0.5": after}},
            {"clip": "idle1.bvh", "model": "runs/y/model", "legs": 1, "before": BEFORE, "after": {"0.5": after}},
            {"clip": "sinusoidal.bvh", "model": "runs/z/model", "legs": 0, "before": BEFORE, "after": {}}]
    text = _groups(rows, "0.5", [{"clip": "ganimator/normal.bvh", "fps": 120.005}])
    assert "meet all bars on 1 of 2: normal.bvh (2 feet, 120.005 fps: skate 1.70 > 1.2)" in text
    assert "The other clips: 1 of 2: idle1.bvh (1 foot: met), sinusoidal.bvh (no feet: not locked)" in text

"""trainer.motion.metrics: the quality metrics behave as their definitions say (issue 3, issue 6 "Must show")."""
import itertools

import numpy as np
import pytest
import scipy.linalg

from conftest import corpus_motion
from trainer.evaluation.baselines import copy_baseline, move_on_ground, recut_baseline
from trainer.errors import UserError
from trainer.motion.metrics import frechet_distance, patched_nn, score
from trainer.motion.motion import Motion, Skeleton, from_local_transforms, local_transforms

KEYS = ["coverage", "global_diversity", "local_diversity", "jitter_ratio", "skate_ratio", "reproduction_score",
        "diversity_score", "harmonic_mean"]


def make_skeleton(scale: float = 1.0) -> Skeleton:
    """A small Y-up biped in centimetres: hips (6 channels), spine, two two-bone legs."""
    R6 = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    R3 = ["Zrotation", "Xrotation", "Yrotation"]
    offsets = np.array([[0, 90, 0], [0, 20, 0], [10, -5, 0], [0, -40, 0], [-10, -5, 0], [0, -40, 0]], float)
    return Skeleton(
        names=["hips", "spine", "lthigh", "lshin", "rthigh", "rshin"],
        parents=np.array([-1, 0, 0, 2, 0, 4]),
        offsets=offsets * scale,
        channels=[R6, R3, R3, R3, R3, R3],
        end_sites={1: np.array([0, 30, 0.0]) * scale, 3: np.array([0, -40, 5.0]) * scale,
                   5: np.array([0, -40, 5.0]) * scale},
    )


def make_walker(frames: int = 150, fps: float = 30.0, speed: float = 90.0, turn: float = 0.3,
                swing: float = 30.0, bend: float = 0.0, scale: float = 1.0, seed: int = 0) -> Motion:
    """A walk on a gently curving path: legs swing `swing` degrees with a 1.1 s period (plus a
    small seeded irregularity), knees bent `bend` degrees more; `speed` cm/s on a circle turning
    `turn` rad/s (not 0)."""
    skel = make_skeleton(scale)
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps  # seconds
    phase = 2 * np.pi * t / 1.1 + 0.3 * np.sin(2 * np.pi * t / 3.7 + rng.uniform(0, 6))
    yaw = turn * t + 0.2 * np.sin(2 * np.pi * t / 2.3)
    data = np.zeros((frames, skel.num_channels))
    r = speed / turn  # a circular arc, so that any frame rate samples the same path
    pos = np.stack([r * (1 - np.cos(turn * t)), np.zeros(frames), r * np.sin(turn * t)], axis=1)
    pos += np.array([5.0, 90.0, -3.0])
    pos[:, 1] += 2.0 * np.sin(2 * phase)
    data[:, 0:3] = pos * scale
    data[:, 3:6] = np.stack([3 * np.sin(phase), 2 * np.sin(2 * phase), np.degrees(yaw)], axis=1)
    data[:, 6:9] = np.stack([np.zeros(frames), 5 * np.sin(2 * phase), 4 * np.sin(phase)], axis=1)
    for k, sign in ((9, 1.0), (15, -1.0)):  # thigh then shin, left then right
        data[:, k + 1] = sign * swing * np.sin(phase)
        data[:, k + 4] = bend + 20 + sign * 20 * np.sin(phase + 1.0)
    return Motion(skeleton=skel, data=data, frame_time=1.0 / fps)


def scaled(m: Motion, factor: float) -> Motion:
    """The same motion in other units: offsets, End Sites and position channels times factor."""
    s = m.skeleton
    skel = Skeleton(list(s.names), s.parents.copy(), s.offsets * factor, [list(c) for c in s.channels],
                    {k: v * factor for k, v in s.end_sites.items()})
    data = m.data.copy()
    for j, start in enumerate(s.channel_offsets()):
        for k, c in enumerate(s.channels[j]):
            if c.endswith("position"):
                data[:, start + k] *= factor
    return Motion(skel, data, m.frame_time)


def moved(m: Motion, yaw: float, shift: np.ndarray, up: int = 1) -> Motion:
    """The motion turned by yaw radians about the up axis and shifted on the ground."""
    trans, rots = local_transforms(m)
    t, r = move_on_ground(trans, rots, up, yaw, np.zeros(3), np.asarray(shift, float))
    return from_local_transforms(m.skeleton, t, r, m.frame_time)


def assert_copy_scores(s: dict) -> None:
    assert set(KEYS) <= set(s) and all(type(v) is float for v in s.values())
    assert s["coverage"] == 1.0
    assert s["global_diversity"] < 1e-6
    assert s["local_diversity"] < 1e-6
    assert s["jitter_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert s["skate_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert s["reproduction_score"] == pytest.approx(1.0, abs=1e-6)
    assert s["diversity_score"] == 0.0 and s["harmonic_mean"] == 0.0


def test_copy_baseline_scores_full_coverage_and_no_diversity():
    m = make_walker()
    assert_copy_scores(score(m, [m]))
    assert_copy_scores(score(m, copy_baseline(m, 3)))


def test_copy_of_a_real_clip():
    m = corpus_motion("ganimator/Crab-dance-long.bvh")
    assert_copy_scores(score(m, [m]))


def test_other_poses_cover_nothing():
    m = make_walker()
    other = make_walker(swing=5.0, bend=70.0, seed=3)  # crouched shuffle: no pose of the input
    s = score(m, [other, other])
    assert s["coverage"] == 0.0
    assert s["local_diversity"] > 0.05 and s["global_diversity"] > 0.05
    assert s["reproduction_score"] < 0.5


def test_coverage_is_per_sample_then_averaged_and_the_union_is_its_own_column():
    """GANimator's evaluate.py: each sample's own coverage, averaged. An input made of a walk then
    a crouched shuffle, and two samples that each copy one of the halves: each covers one half
    (coverage about 0.43), together they cover both (union about 0.86; the windows across the
    seam are in neither)."""
    walk, shuffle = make_walker(frames=120), make_walker(frames=120, swing=5.0, bend=70.0, seed=3)
    m = Motion(walk.skeleton, np.concatenate([walk.data, shuffle.data]), walk.frame_time)
    s = score(m, [walk, shuffle])
    W, windows = 30, 240 - 30 + 1
    each = (120 - W + 1) / windows  # a copy of 120 frames holds 91 of the input's 211 windows
    assert s["coverage"] == pytest.approx(each, abs=2 / windows)
    assert s["coverage_union"] == pytest.approx(2 * each, abs=3 / windows)
    assert score(m, [walk])["coverage"] == pytest.approx(each, abs=2 / windows)
    assert score(m, [walk, walk])["coverage_union"] == pytest.approx(each, abs=2 / windows)


def test_recut_is_covered_and_diverse():
    m = make_walker(frames=240)
    s = score(m, recut_baseline(m, 4, seed=1))
    assert s["coverage"] > 0.5
    assert s["diversity_score"] > 0.3 and s["reproduction_score"] > 0.3
    assert 0.0 < s["harmonic_mean"] <= 1.0
    # SinMDM's three-term harmonic mean = 3 / (1/reproduction + 2/diversity)
    assert s["harmonic_mean"] == pytest.approx(3 / (1 / s["reproduction_score"] + 2 / s["diversity_score"]))


def test_units_do_not_matter():
    m = make_walker(frames=180)
    samples = recut_baseline(m, 3, seed=2) + [make_walker(frames=200, swing=20.0, seed=5)]
    a = score(m, samples)
    b = score(scaled(m, 100.0), [scaled(s, 100.0) for s in samples])
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-6, abs=1e-9), k


def test_turning_and_moving_a_sample_on_the_ground_changes_nothing():
    m = make_walker(frames=180)
    samples = [make_walker(frames=200, swing=25.0, turn=-0.6, seed=4), recut_baseline(m, 1, seed=7)[0]]
    a = score(m, samples)
    b = score(m, [moved(samples[0], 2.1, [300.0, 0.0, -120.0]), moved(samples[1], -0.7, [-50.0, 0.0, 80.0])])
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-6, abs=1e-9), k


def test_frame_rate_does_not_matter():
    m30 = make_walker(frames=150, fps=30.0)
    m60 = make_walker(frames=299, fps=60.0)  # the same walk, twice as many frames over 4.97 s
    s = score(m60, [m30])
    assert s["coverage"] == 1.0 and s["local_diversity"] < 1e-6 and s["global_diversity"] < 1e-6
    assert s["jitter_ratio"] == pytest.approx(1.0, abs=1e-6)


def z_up(m: Motion) -> Motion:
    """The same motion in a Z-up world: the root's global transform turned +90 degrees about X."""
    trans, rots = local_transforms(m)
    Rx = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    trans[:, 0] = trans[:, 0] @ Rx.T
    rots[:, 0] = Rx @ rots[:, 0]
    return from_local_transforms(m.skeleton, trans, rots, m.frame_time)


def test_a_z_up_world_scores_like_a_y_up_one():
    m = make_walker(frames=150)
    samples = [make_walker(frames=160, swing=22.0, seed=8), recut_baseline(m, 1, seed=4)[0]]
    a = score(m, samples, up_axis=1)
    b = score(z_up(m), [z_up(s) for s in samples], up_axis=2)
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-6, abs=1e-9), k


def brute_force_patched_nn(cost: np.ndarray, tmin: int) -> float:
    """Every cut of range(L) into segments of >= tmin frames, each at its best input offset."""
    L, Lt = cost.shape

    def seg(l: int, i: int) -> float:
        return min(sum(cost[l + m, k + m] for m in range(i - l)) for k in range(Lt - (i - l) + 1)) \
            if i - l <= Lt else np.inf

    best = np.inf
    for r in range(L):
        for cuts in itertools.combinations(range(1, L), r):
            bounds = (0,) + cuts + (L,)
            if all(b - a >= tmin for a, b in zip(bounds, bounds[1:])):
                best = min(best, sum(seg(a, b) for a, b in zip(bounds, bounds[1:])))
    return best / L


@pytest.mark.parametrize("L,Lt,tmin,seed", [(7, 5, 2, 0), (9, 6, 3, 1), (10, 4, 2, 2), (8, 8, 3, 3), (6, 9, 2, 4)])
def test_patched_nn_matches_brute_force(L, Lt, tmin, seed):
    cost = np.random.default_rng(seed).uniform(0.0, 1.0, (L, Lt))
    assert patched_nn(cost, tmin) == pytest.approx(brute_force_patched_nn(cost, tmin), rel=1e-12)


def test_patched_nn_of_a_recut_is_zero():
    x = np.random.default_rng(0).normal(size=(40, 3))
    gen = np.concatenate([x[20:32], x[5:17], x[28:40]])  # pieces of 12 frames
    cost = np.linalg.norm(gen[:, None] - x[None], axis=-1)
    assert patched_nn(cost, 10) == pytest.approx(0.0, abs=1e-12)
    assert patched_nn(cost, 13) > 0.0  # pieces that short are not allowed


def test_frechet_distance_matches_the_textbook_formula():
    rng = np.random.default_rng(0)
    X1 = rng.normal(size=(40, 6)) @ rng.normal(size=(6, 6))
    X2 = rng.normal(size=(30, 6)) @ rng.normal(size=(6, 6)) + 0.5
    mu1, mu2, S1, S2 = X1.mean(0), X2.mean(0), np.cov(X1, rowvar=False), np.cov(X2, rowvar=False)
    expected = (mu1 - mu2) @ (mu1 - mu2) + np.trace(S1 + S2 - 2 * scipy.linalg.sqrtm(S1 @ S2).real)
    assert frechet_distance(X1, X2) == pytest.approx(expected, rel=1e-8)
    assert frechet_distance(X1, X1) == pytest.approx(0.0, abs=1e-8)


def test_too_short_motions_are_refused_by_name():
    m = make_walker(frames=100)
    with pytest.raises(UserError, match="sample 0 has 20 frames"):
        score(m, [make_walker(frames=20)])


def test_skate_ratio_counts_only_sliding_on_the_ground():
    from trainer.motion.metrics import foot_skate, skate_ratio

    F, up, fps = 40, 1, 30.0
    t = np.arange(F)
    planted = np.zeros((F, 2, 3))  # point 0: a foot that steps (slides 0.01 / frame when down); 1: a hand in the air
    down = (t // 10) % 2 == 0
    planted[:, 0, 2] = np.concatenate([[0.0], np.cumsum(np.where(down[:-1], 0.01, 0.05))])  # step t -> t+1
    planted[:, 0, 1] = np.where(down, 0.0, 0.1)
    planted[:, 1] = [0.0, 0.8, 0.0]
    planted[:, 1, 0] = 0.02 * t  # moves, but never comes near the ground: not counted
    s, n = foot_skate(planted, np.array([0]), up, 0.0, fps)
    on = down[:-1]
    assert n == on.sum() and s == pytest.approx(0.01 * fps * on.sum())
    assert skate_ratio(planted, [planted], up, fps) == pytest.approx(1.0)
    sliding = planted.copy()
    sliding[:, 0, 2] = 0.02 * t  # slides twice as fast while down (and slower in the air: not counted)
    assert skate_ratio(planted, [sliding], up, fps) == pytest.approx(2.0)
    lifted = planted.copy()
    lifted[:, 0, 1] += 0.05  # never comes down to where the input's foot was planted: no sliding at all
    assert skate_ratio(planted, [lifted], up, fps) == 0.0
    still = planted.copy()
    still[:, 0, 2] = 0.0  # an input whose grounded points never slide: no scale for the ratio
    assert np.isnan(skate_ratio(still, [planted], up, fps))

"""trainer/motion/resample.py: slerp for rotations, linear for positions, frame_time = 1 / fps, the same
duration, the last frame held (never extrapolated)."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import corpus_motion
from scipy.spatial.transform import Rotation, Slerp

from trainer.motion.features import make_spec
from trainer.motion.fk import motion_positions
from trainer.motion.motion import Motion, Skeleton, local_transforms
from trainer.motion.resample import MAX_FRAMES, resample, resample_times


def clip(frames: int, frame_time: float, seed: int = 0) -> Motion:
    """Root (6 channels, ZXY), a ZYX joint, a joint with a constant and an animated position."""
    rng = np.random.default_rng(seed)
    skel = Skeleton(["root", "a", "b"], np.array([-1, 0, 1]), np.array([[0.0, 0, 0], [0, 5, 0], [0, 0, 3]]),
                    [["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
                     ["Zrotation", "Yrotation", "Xrotation"],
                     ["Xposition", "Yposition", "Xrotation", "Yrotation", "Zrotation"]],
                    end_sites={2: np.array([1.0, 0, 0])})
    t = np.arange(frames) * frame_time
    data = np.zeros((frames, skel.num_channels))
    data[:, 0:3] = np.stack([10 * np.sin(t), 50 + np.cos(3 * t), 30 * t], -1)
    data[:, 3:9] = np.cumsum(rng.normal(0, 2, size=(frames, 6)), axis=0) + 40 * np.sin(t)[:, None]
    data[:, 9] = 0.75            # b: constant position channel
    data[:, 10] = np.sin(2 * t)  # b: animated position channel
    data[:, 11:14] = 20 * np.cos(t)[:, None] + np.arange(3)
    return Motion(skel, data, frame_time)


def test_same_rate_is_the_same_motion():
    m = clip(50, 1 / 30)
    r = resample(m, 30)
    assert r.num_frames == 50 and r.frame_time == 1 / 30
    assert np.abs(motion_positions(r) - motion_positions(m)).max() < 1e-12
    assert np.abs(local_transforms(r)[1] - local_transforms(m)[1]).max() < 1e-12


def test_120_to_30_takes_every_fourth_frame():
    m = clip(121, 1 / 120)
    r = resample(m, 30)
    assert r.num_frames == 31 and r.frame_time == 1 / 30
    assert np.abs(motion_positions(r) - motion_positions(m)[::4]).max() < 1e-12
    _, rots = local_transforms(m)
    assert np.abs(local_transforms(r)[1] - rots[::4]).max() < 1e-12


@pytest.mark.parametrize("frames,frame_time,fps", [(121, 1 / 120, 30), (360, 0.008333, 30), (742, 0.016667, 30),
                                                   (42, 0.041667, 30), (10, 1 / 30, 25), (10, 1 / 30, 24),
                                                   (600, 1.0, 30), (2, 1 / 30, 120), (1, 1 / 30, 30)])
def test_frame_count_and_duration(frames, frame_time, fps):
    m = clip(frames, frame_time)
    r = resample(m, fps)
    D = (frames - 1) * frame_time
    assert r.num_frames == round(D * fps) + 1
    assert r.frame_time == 1 / fps
    assert abs((r.num_frames - 1) / fps - D) <= 0.5 / fps + 1e-12
    assert np.abs(motion_positions(r)[0] - motion_positions(m)[0]).max() < 1e-12  # frame 0 kept
    src = resample_times(frames, frame_time, fps)
    assert src[0] == 0 and np.all(np.diff(src) >= 0) and src[-1] <= frames - 1


def test_last_frame_is_held_not_extrapolated():
    m = clip(10, 1 / 30)  # 0.3 s; at 25 fps: 9 frames, the last one at 0.32 s
    r = resample(m, 25)
    assert r.num_frames == 9
    assert np.abs(motion_positions(r)[-1] - motion_positions(m)[-1]).max() < 1e-12


def test_slerp_and_linear_midpoints():
    m = clip(2, 1.0, seed=3)
    r = resample(m, 2.0)  # frames at 0, 0.5 and 1 s
    assert r.num_frames == 3
    trans, rots = local_transforms(m)
    rtrans, rrots = local_transforms(r)
    np.testing.assert_allclose(rtrans[1], 0.5 * (trans[0] + trans[1]), atol=1e-12)
    for j in range(3):
        ref = Slerp([0, 1], Rotation.from_matrix(rots[:, j]))(0.5).as_matrix()
        np.testing.assert_allclose(rrots[1, j], ref, atol=1e-12)
    np.testing.assert_allclose(rrots[[0, 2]], rots, atol=1e-12)


def test_constant_channels_stay_exactly_constant():
    m = clip(97, 1 / 60)
    r = resample(m, 24)
    assert m.data.shape[1] == 14 and np.all(r.data[:, 9] == 0.75)
    m.data[:, 10] = -2.5  # with both of b's position channels constant, the resampled b is static
    assert make_spec(resample(m, 24)).static_positions == [[2, 0, 0.75], [2, 1, -2.5]]


def test_rotations_take_the_shorter_arc():
    skel = Skeleton(["r"], np.array([-1]), np.zeros((1, 3)), [["Yrotation", "Xrotation", "Zrotation"]])
    m = Motion(skel, np.array([[170.0, 0, 0], [-170.0, 0, 0]]), 1.0)  # 20 degrees apart, not 340
    r = resample(m, 4)
    assert r.num_frames == 5
    np.testing.assert_allclose(r.data[:, 0], [170, 175, 180, 185, 190], atol=1e-9)


@pytest.mark.parametrize("fps", [0, -30, float("nan"), float("inf"), "fast", None])
def test_bad_rates_are_refused(fps):
    with pytest.raises(ValueError, match="fps"):
        resample(clip(5, 1 / 30), fps)


def test_absurd_upsampling_is_refused():
    with pytest.raises(ValueError, match=str(MAX_FRAMES)):
        resample(clip(5, 1 / 30), 1e9)


@pytest.mark.parametrize("name,frames", [("ganimator/normal.bvh", 91), ("ManipNet/cup1.bvh", 1001),
                                         ("ganimator/Gangnam-Style.bvh", 372)])
def test_corpus_clips_at_30_fps(name, frames):
    """Resampled poses stay near the input's, interpolated linearly at the same times."""
    m = corpus_motion(name)
    r = resample(m, 30)
    assert r.num_frames == frames
    p, q = motion_positions(m), motion_positions(r)
    src = resample_times(m.num_frames, m.frame_time, 30)
    i0 = np.minimum(np.floor(src).astype(int), m.num_frames - 2)
    u = (src - i0)[:, None, None]
    lin = (1 - u) * p[i0] + u * p[i0 + 1]
    assert np.abs(q - lin).max() < 0.01 * m.skeleton.rest_size()

"""trainer.learn.tempo: the clip at other speeds, as extra sources of training crops."""
import numpy as np
import pytest

from trainer.learn.tempo import at_speed, tempo_features, tempo_speeds
from trainer.contract.vectors import small_motion


def test_speeds_are_symmetric_in_log_and_include_the_clips_own():
    s = tempo_speeds(0.2)
    assert s.shape == (5,) and s[0] == pytest.approx(1 / 1.2) and s[-1] == pytest.approx(1.2)
    assert s[2] == pytest.approx(1.0) and np.allclose(np.log(s), -np.log(s[::-1]))
    assert tempo_speeds(0).tolist() == [1.0]


def test_a_faster_version_is_shorter_and_keeps_the_poses_and_the_path():
    m = small_motion(121)  # 4 s at 30 fps
    fast, slow = at_speed(m, 2.0), at_speed(m, 0.5)
    assert fast.num_frames == 61 and slow.num_frames == 241 and fast.frame_time == m.frame_time
    np.testing.assert_allclose(fast.data[:, :3], m.data[::2, :3], atol=1e-9)  # every 2nd frame's root position
    np.testing.assert_allclose(slow.data[::2, :3], m.data[:, :3], atol=1e-9)
    assert at_speed(m, 1.0) is m


def test_each_speed_is_encoded_with_the_clips_spec_and_speed_one_is_the_clip(tmp_path):
    from trainer.motion.bvh import save_bvh
    from trainer.learn.config import TrainConfig
    from trainer.learn.clip import load_clip, tempo_versions
    from trainer.learn.train import Trainer

    save_bvh(small_motion(120), tmp_path / "w.bvh")
    cfg = TrainConfig(width=8, depth=1, kernel=3, time_dim=8, batch=32, crop_frames=40, tempo=0.5)
    clip = load_clip(str(tmp_path / "w.bvh"), cfg, 3)
    xs = tempo_features(clip.motion, clip.spec, tempo_speeds(0.5))
    assert [x.shape[0] for x in xs] == [clip.x.shape[0]] * 5
    assert [x.shape[1] for x in xs] == [179, 147, 120, 98, 80]  # round(119 / speed) + 1
    np.testing.assert_array_equal(xs[2], clip.x)
    zs = tempo_versions(cfg, clip)
    np.testing.assert_array_equal(zs[2], clip.z)
    tr = Trainer(cfg, clip)
    assert tr.data.shape[1] == sum(z.shape[1] for z in zs)
    x0, _, _ = tr.batch()
    assert x0.shape == (32, clip.z.shape[0], 40)
    # every crop is a contiguous piece of one version
    pieces = [np.lib.stride_tricks.sliding_window_view(z, 40, axis=1) for z in zs]
    for c in x0.numpy():
        assert any((p == c[:, None, :]).all(axis=(0, 2)).any() for p in pieces)

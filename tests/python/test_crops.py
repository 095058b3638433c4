"""trainer.learn.crops: crop starts that show every frame of the clip about equally often."""
import numpy as np
import pytest

from trainer.learn.crops import even_start_weights, frame_coverage


@pytest.mark.parametrize("F,L", [(384, 127), (201, 64), (91, 64), (358, 64), (1000, 200)])
def test_the_clips_ends_are_seen_nearly_as_often_as_its_middle(F, L):
    p = even_start_weights(F, L)
    assert p.shape == (F - L + 1,) and p.min() >= 0 and p.sum() == pytest.approx(1.0)
    c = frame_coverage(p, L)
    assert c.shape == (F,) and c.sum() == pytest.approx(L)  # every crop covers L frames
    assert c[0] > 0.6 * c.mean() and c[-1] > 0.6 * c.mean() and c.max() < 1.5 * c.mean()
    uniform = frame_coverage(np.full(F - L + 1, 1 / (F - L + 1)), L)
    assert uniform[0] < 0.1 * uniform.mean()  # what the weights fix


def test_a_crop_as_long_as_the_clip_has_one_start_and_a_longer_one_is_refused():
    assert even_start_weights(64, 64).tolist() == [1.0]
    with pytest.raises(ValueError, match="do not fit"):
        even_start_weights(63, 64)


def test_the_trainer_draws_its_crops_with_these_weights(tmp_path):
    from trainer.motion.bvh import save_bvh
    from trainer.learn.config import TrainConfig
    from trainer.learn.clip import load_clip
    from trainer.learn.train import Trainer
    from trainer.contract.vectors import small_motion

    save_bvh(small_motion(120), tmp_path / "w.bvh")
    firsts = {}
    for mode in ("even", "uniform"):
        cfg = TrainConfig(width=8, depth=1, kernel=3, time_dim=8, batch=64, crop_frames=40, crop_sampling=mode)
        tr = Trainer(cfg, load_clip(str(tmp_path / "w.bvh"), cfg, 3))
        hits = 0
        for _ in range(20):
            x0, _, _ = tr.batch()
            hits += int((x0[:, :, 0] == tr.data[:, 0]).all(dim=1).sum())  # crops that start at frame 0
        firsts[mode] = hits
    # 1280 crops: even weights put about 0.7 * 40 / 120 of them at the start, uniform about 1 / 81
    assert firsts["even"] > 100 > 50 > firsts["uniform"]


def test_segment_weights_never_cross_a_boundary_and_share_by_length():
    from trainer.learn.crops import segment_start_weights

    lengths, L = [120, 100, 30, 144], 40
    w = segment_start_weights(lengths, L)
    assert w.shape == (sum(lengths),) and w.min() >= 0 and w.sum() == pytest.approx(1.0)
    offs = np.cumsum([0] + lengths)
    for n, a in zip(lengths, offs[:-1]):
        seg = w[a:a + n]
        if n < L:
            assert seg.sum() == 0  # too short for one crop
        else:
            assert seg[n - L + 1:].sum() == 0  # a crop starting there would run into the next clip
            assert seg.sum() == pytest.approx(n / (120 + 100 + 144))
            np.testing.assert_allclose(seg[:n - L + 1] / seg.sum(), even_start_weights(n, L))
    u = segment_start_weights([50], 10, even=False)
    np.testing.assert_allclose(u[:41], 1 / 41) and np.testing.assert_array_equal(u[41:], 0)
    with pytest.raises(ValueError, match="do not fit"):
        segment_start_weights([10, 20], 21)

"""trainer.crops: crop starts that show every frame of the clip about equally often."""
import numpy as np
import pytest

from trainer.crops import even_start_weights, frame_coverage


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
    from trainer.bvh import save_bvh
    from trainer.config import TrainConfig
    from trainer.train import Trainer, load_clip
    from trainer.vectors import small_motion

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

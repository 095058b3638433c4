"""trainer.learn.convergence: the training's last line says whether the loss was still falling."""
import math

import pytest

from trainer.learn.convergence import MIN_STEPS, STILL_FALLING, describe, last_quarter_drop


def test_a_flat_curve_has_levelled_off_and_a_falling_one_has_not():
    flat = [0.05] * 800
    assert last_quarter_drop(flat) == pytest.approx(0.0)
    falling = [math.exp(-k / 400) for k in range(800)]  # the loss halves every ~277 steps
    drop = last_quarter_drop(falling)
    assert drop == pytest.approx(1 - math.exp(-200 / 400), rel=1e-6)  # the two quarters' centres are 200 steps apart
    assert drop > STILL_FALLING


def test_the_geometric_mean_is_not_led_by_a_few_high_noise_steps():
    """Step losses at random noise levels: one step in ten is 100x the others. Equal quarters read
    flat; the same curve scaled down by 20 % in its last quarter reads as a 20 % drop."""
    base = [5.0 if k % 10 == 0 else 0.05 for k in range(1000)]
    assert last_quarter_drop(base) == pytest.approx(0.0, abs=1e-9)
    lower = base[:750] + [0.8 * v for v in base[750:]]
    assert last_quarter_drop(lower) == pytest.approx(0.2, rel=1e-6)


def test_too_short_or_broken_runs_say_nothing():
    assert last_quarter_drop([0.1] * (MIN_STEPS - 1)) is None
    assert last_quarter_drop([0.1] * 500 + [float("nan")]) is None
    assert last_quarter_drop([0.1] * 500 + [0.0]) is None
    assert "too few steps" in describe(None, 10, 0, "m")


def test_describe_says_what_to_run_next():
    line = describe(0.17, 10, 0, "models/crab")
    assert line.startswith("budget: the loss still fell 17% over the last quarter")
    assert "the model was still learning when its 10 minutes ran out" in line
    assert "--minutes 20 --resume continues this run into models/crab" in line
    assert "--max-steps 4000 --resume" in describe(0.17, 10, 2000, "m")
    assert describe(0.04, 10, 0, "m") == "budget: the loss had levelled off (it fell 4% over the last quarter of the run)"


def test_the_evaluation_reads_the_signal_from_its_loss_log(tmp_path):
    """evaluate.with_loss_drop: train.loss_drop from losses.json's 10-step means, for cached results too."""
    import json

    from trainer.evaluation.evaluate import with_loss_drop

    rows = [[10 * (k + 1), float(k), 0.1 if k < 150 else 0.08] for k in range(200)]  # [step, seconds, mean loss]
    (tmp_path / "losses.json").write_text(json.dumps(rows))
    r = with_loss_drop({"train": {"steps": 2000}}, tmp_path)
    assert r["train"]["loss_drop"] == pytest.approx(0.2)
    assert with_loss_drop({"train": {"loss_drop": 0.5}}, tmp_path)["train"]["loss_drop"] == 0.5  # kept
    assert "train" not in with_loss_drop({"rows": []}, tmp_path)  # a peer or baseline result has no training
    assert with_loss_drop({"train": {}}, tmp_path / "nowhere")["train"]["loss_drop"] is None

"""trainer.learn.calibrate: the output smoothing is the smallest sigma that makes samples as smooth as the clip."""
import numpy as np
import pytest

from test_sample import CFG, model_dir  # noqa: F401  (the tiny trained model fixture)
from trainer.learn.calibrate import SAMPLES, SEED, SIGMAS, calibrate_smoothing, describe, is_current
from trainer.learn.manifest import load_model_dir
from trainer.learn.clip import load_clip


def clip_net(manifest, model_dir, noise: float):
    """A fake denoiser that always answers the clip itself plus `noise` of frame-to-frame noise."""
    z = np.fromfile(model_dir / "clip.f32", dtype="<f4").reshape(manifest["features"]["num_channels"], -1)
    rng = np.random.default_rng(0)

    def net(x, t):
        return np.broadcast_to(z, x.shape) + noise * rng.standard_normal(x.shape)
    return net


@pytest.fixture(scope="module")
def setup(model_dir):  # noqa: F811
    manifest, _ = load_model_dir(model_dir)
    clip = load_clip(str(model_dir / "clip.bvh"), CFG, 3)
    return manifest, model_dir, clip.motion


def test_a_model_that_copies_the_clip_needs_no_smoothing(setup):
    manifest, d, motion = setup
    sigma, table = calibrate_smoothing(manifest, clip_net(manifest, d, 0.0), motion)
    assert sigma == 0.0 and table[0][1] == pytest.approx(1.0, abs=1e-3)


def test_jerky_samples_get_the_smallest_sigma_that_reaches_the_target(setup):
    manifest, d, motion = setup
    sigma, table = calibrate_smoothing(manifest, clip_net(manifest, d, 0.3), motion)
    assert sigma > 0 and table[-1][0] == sigma and table[-1][1] <= 1.0
    assert all(r > 1.0 for _, r in table[:-1])  # every smaller candidate was too jerky
    ratios = [r for _, r in table]
    assert ratios == sorted(ratios, reverse=True)


def test_the_largest_candidate_when_nothing_is_smooth_enough(setup):
    manifest, d, motion = setup
    sigma, table = calibrate_smoothing(manifest, clip_net(manifest, d, 0.3), motion, sigmas=(0.0, 0.5))
    assert sigma == 0.5 and len(table) == 2 and table[-1][1] > 1.0


def test_describe_says_when_the_largest_sigma_is_not_smooth_enough():
    rec = {"target_jitter_ratio": 1.0, "sigma_jitter_ratio": [[0.0, 3.1], [4.0, 0.97]]}
    assert describe(rec) == "output smoothing: sigma 4 frames (jitter ratio 0.97 of the clip's, target 1)"
    assert describe(dict(rec, variety=0.95)).startswith("output smoothing at variety 0.95: sigma 4 frames")
    rec["sigma_jitter_ratio"][-1] = [8.0, 1.28]
    assert "sigma 8 frames, the largest tried, leaves the samples jerkier than the target (jitter ratio 1.28" in describe(rec)


def test_a_calibration_with_other_candidates_is_not_current(setup):
    manifest, _, _ = setup
    rec = dict(manifest["training"]["smoothing_calibration"], candidates=list(SIGMAS[:8]))  # before 5, 6 and 8 were tried
    assert not is_current({"training": {"smoothing_calibration": rec}})
    assert is_current({"training": {"smoothing_calibration": dict(rec, candidates=list(SIGMAS))}})


def test_train_writes_the_calibrated_sigma_into_the_manifest(setup):
    manifest, _, _ = setup
    cal = manifest["training"]["smoothing_calibration"]
    assert manifest["sampling"]["smoothing"] == cal["sigma_jitter_ratio"][-1][0] in SIGMAS
    assert cal["samples"] == SAMPLES and cal["seed"] == SEED and is_current(manifest)


def test_calibrate_command_redoes_an_old_calibration_in_place(model_dir, tmp_path, capsys):  # noqa: F811
    import json
    import shutil

    from trainer.__main__ import main
    from trainer.evaluation.evaluate import ensure_calibrated

    d = tmp_path / "m"
    shutil.copytree(model_dir, d)
    m = json.loads((d / "manifest.json").read_text())
    m["sampling"]["smoothing"] = 4.0
    m["training"]["smoothing_calibration"] = {"target_jitter_ratio": 1.0, "sigma_jitter_ratio": [[0.0, 9.0]]}  # pre-seed format
    (d / "manifest.json").write_text(json.dumps(m))
    assert not is_current(m)
    ensure_calibrated(d)  # what the evaluation does with a cached model calibrated the old way
    new, _ = load_model_dir(d)
    assert is_current(new) and new["sampling"]["smoothing"] == new["training"]["smoothing_calibration"]["sigma_jitter_ratio"][-1][0]
    assert main(["calibrate", str(d), "--target", "0.5"]) == 0
    again, _ = load_model_dir(d)
    assert again["training"]["smoothing_calibration"]["target_jitter_ratio"] == 0.5 and not is_current(again)
    before, after = (dict(m["sampling"]["smoothing_by_variety"]) for m in (new, again))
    assert before.keys() == after.keys() and all(after[v] >= before[v] for v in before)  # a lower target needs at least as much
    out = capsys.readouterr().out
    assert "sampling.smoothing = " in out and "output smoothing" in out and ": sigma " in out


def test_calibrate_names_the_missing_clip_and_writes_nothing(model_dir, tmp_path, capsys):  # noqa: F811
    import shutil

    from trainer.__main__ import main

    d = tmp_path / "m"
    shutil.copytree(model_dir, d)
    (d / "clip.bvh").unlink()
    before = (d / "manifest.json").read_bytes()
    assert main(["calibrate", str(d)]) != 0
    assert f"{d / 'clip.bvh'}: the training clip is missing" in capsys.readouterr().err
    assert (d / "manifest.json").read_bytes() == before
    assert main(["calibrate", str(model_dir), "--target", "0"]) != 0
    assert "--target: expected a jitter ratio > 0" in capsys.readouterr().err

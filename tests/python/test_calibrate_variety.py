"""trainer.learn.calibrate_variety: the default variety is the most novel one that keeps most of
the coverage the model can reach, it is written into the manifest, and sampling uses it."""
import json
import shutil

import numpy as np
import pytest

from test_sample import CFG, model_dir  # noqa: F401  (the tiny trained model fixture)
from trainer.__main__ import main
from trainer.learn import calibrate_variety as cv
from trainer.learn.clip import load_clip
from trainer.learn.diffusion import respaced_timesteps
from trainer.learn.manifest import load_model_dir, manifest_problems
from trainer.learn.sample import clip_features, default_variety, generate
from trainer.learn.sdedit import variety_step


@pytest.fixture(scope="module")
def setup(model_dir):  # noqa: F811
    manifest, _ = load_model_dir(model_dir)
    return manifest, load_clip(str(model_dir / "clip.bvh"), CFG, 3).motion, clip_features(model_dir, manifest)


def copy_with_variety(model_dir, tmp_path, variety: float, **calibration) -> tuple:
    """A copy of the model folder whose manifest says sampling.variety = variety (and has the
    given training.variety_calibration fields changed): (folder, manifest)."""
    d = tmp_path / "m"
    shutil.copytree(model_dir, d)
    m = json.loads((d / "manifest.json").read_text())
    m["sampling"]["variety"] = variety
    m["training"]["variety_calibration"].update(calibration)
    (d / "manifest.json").write_text(json.dumps(m))
    return d, m


def test_choose_keeps_the_highest_variety_within_keep_of_the_best_coverage():
    table = [[1.0, 0.30], [0.97, 0.70], [0.95, 0.86], [0.9, 0.95], [0.5, 1.0]]
    assert cv.choose(table, 0.85) == 0.95  # 0.86 >= 0.85 x 1.0; 0.70 is not
    assert cv.choose(table, 0.95) == 0.9
    assert cv.choose(table, 1.0) == 0.5
    assert cv.choose(table, 0.3) == 1.0
    assert cv.choose([[1.0, 0.0], [0.5, 0.0]]) == 1.0  # nothing reproduced anywhere: fully new


def test_choose_steps_down_to_the_highest_kept_variety_whose_locked_feet_stay_planted():
    table = [[1.0, 0.30], [0.98, 0.90], [0.95, 0.92], [0.9, 0.95], [0.5, 1.0]]
    assert cv.choose(table, 0.85) == 0.98  # coverage alone
    skates = {1.0: 1.0, 0.98: 1.8, 0.95: 1.1, 0.9: 0.9, 0.5: 0.8}
    assert cv.choose(table, 0.85, skates, 1.2) == 0.95  # 0.98's feet slide; 1.0 is not kept for its coverage
    assert cv.choose(table, 0.85, skates, 1.0) == 0.9
    assert cv.choose(table, 0.85, {v: 2.0 for v in skates}, 1.2) == 0.98  # no kept variety plants them: coverage decides
    assert cv.choose(table, 0.85, {v: None for v in skates}, 1.2) == 0.98  # no feet: coverage decides
    assert cv.choose(table, 0.85, {0.98: None, 0.95: 1.0}, 1.2) == 0.95  # the feet found at one, not the other


def test_describe_says_when_the_feet_moved_the_default():
    rec = {"keep": 0.85, "takes": 3, "feet": 1.2, "variety_coverage": [[0.98, 0.9, 1.0], [0.95, 0.92, 1.0], [0.5, 0.95, 0.0]],
           "variety_skate": [[0.98, 1.84], [0.95, 1.03], [0.5, 0.9]]}
    assert "more novel ones up to 0.98 show nearly as much, but their feet, locked, slide 1.84x" in cv.describe(rec, 0.95)
    rec["variety_skate"] = [[0.98, None], [0.95, 1.03], [0.5, 0.9]]
    assert "up to 0.98 show nearly as much, but their feet never stand" in cv.describe(rec, 0.95)
    rec["variety_skate"] = [[0.98, 1.5], [0.95, 1.4], [0.5, 1.3]]
    assert "its feet, locked, slide 1.50x the clip's (no variety tried keeps them within 1.2x)" in cv.describe(rec, 0.98)
    rec["variety_skate"] = [[0.98, 1.0], [0.95, 1.0], [0.5, 1.0]]
    assert "feet" not in cv.describe(rec, 0.98)
    del rec["feet"]
    assert "feet" not in cv.describe(rec, 0.98)  # calibrated before the feet counted


def test_locked_skate_measures_the_feet_after_the_lock_and_is_none_without_feet():
    from trainer.contract.vectors_footlock import creature_motion, folded_reference
    from trainer.motion.footlock import foot_lock
    from trainer.motion.metrics import metric_positions, skate_ratio

    ref, walk = creature_motion(False), creature_motion(True)
    got = cv.locked_skate(ref, [walk, walk], 1)
    locked = metric_positions(foot_lock(walk, ref, 1)[0])
    assert got == round(skate_ratio(metric_positions(ref), [locked, locked], 1), 4)
    assert cv.locked_skate(ref, [walk, walk], 1, metric_positions(ref)) == got  # the clip's positions given
    assert got < skate_ratio(metric_positions(ref), [metric_positions(walk)], 1)  # the lock holds some of the slide
    assert cv.locked_skate(folded_reference(), [walk], 1) is None  # no feet: the lock leaves it as generated
    flying = creature_motion(True, up_shift=30.0)  # never planted: counted as generated, as sampling hands it out
    assert cv.locked_skate(ref, [flying], 1) is None
    assert cv.locked_skate(ref, [walk, flying], 1) == round(
        skate_ratio(metric_positions(ref), [locked, metric_positions(flying)], 1), 4)


def test_a_model_that_copies_the_clip_stays_fully_new(setup):
    """A net that answers the clip itself covers it from noise already: nothing to gain lower."""
    manifest, motion, z = setup
    net = lambda x, t: np.broadcast_to(z[:, : x.shape[2]], x.shape).astype(np.float32)  # noqa: E731
    variety, table = cv.calibrate_variety(manifest, net, motion, z, n=2)
    assert [row[0] for row in table] == list(cv.VARIETIES)
    assert table[0][1] == pytest.approx(1.0) and variety == 1.0


def test_a_model_that_only_keeps_its_start_gets_a_low_variety(setup):
    """A net that calls its input clean returns where sampling started: the clip at low variety,
    noise at variety 1, so coverage falls with the variety and the default moves below 1."""
    manifest, motion, z = setup
    identity = lambda x, t: x.astype(np.float32)  # noqa: E731
    variety, table = cv.calibrate_variety(manifest, identity, motion, z, n=2)
    cov = dict((row[0], row[1]) for row in table)
    assert cov[0.5] > cov[1.0] and variety < 1.0
    assert cov[variety] >= cv.KEEP * max(cov.values())
    assert all(c < cv.KEEP * max(cov.values()) for v, c, *_ in table if v > variety)


def test_each_variety_gets_the_smallest_sigma_that_makes_its_samples_as_smooth_as_the_clip(setup):
    """A net that calls its input clean returns the noised start: pure noise at variety 1 (the most
    jitter, the most smoothing), nearly the clip at 0.5 (the least)."""
    from trainer.learn.calibrate import SIGMAS, smallest_sigma
    from trainer.learn.sample import sample_features
    from trainer.motion.metrics import metric_positions

    manifest, motion, z = setup
    identity = lambda x, t: x.astype(np.float32)  # noqa: E731
    _, table = cv.calibrate_variety(manifest, identity, motion, z, n=2)
    sigma = {row[0]: row[2] for row in table}
    assert sigma[1.0] > sigma[0.5] and all(s in SIGMAS for s in sigma.values())
    for v, _, s, jitter, *_ in table:
        assert jitter[-1][0] == s and (jitter[-1][1] <= 1.0 or s == SIGMAS[-1])
    frames = int(manifest["training"]["clip_frames"])
    feats = sample_features(manifest, identity, 2, frames, cv.STEPS, cv.SEED, variety=0.9, clip=z)
    assert smallest_sigma(manifest, feats, metric_positions(motion))[0] == sigma[0.9]


def test_network_calls_count_the_steps_each_variety_visits():
    ts = respaced_timesteps(1000, 50)
    assert cv.network_calls(1000, 50, (1.0,), takes=1) == 50
    assert cv.network_calls(1000, 50, (0.5,), takes=1) == 1 + sum(t < variety_step(0.5, 1000) for t in ts)
    assert cv.network_calls(1000, takes=1) < 50 * len(cv.VARIETIES)
    assert cv.network_calls(1000) == cv.TAKES * cv.network_calls(1000, takes=1)  # every take of every sample


def test_training_writes_the_variety_and_sampling_uses_it(setup, model_dir, tmp_path):  # noqa: F811
    manifest, _, _ = setup
    rec = manifest["training"]["variety_calibration"]
    assert manifest["sampling"]["variety"] == cv.choose(rec["variety_coverage"], rec["keep"], dict(rec["variety_skate"]), rec["feet"])
    assert [v for v, _ in rec["variety_skate"]] == list(cv.VARIETIES) and rec["feet"] == cv.FEET
    assert cv.is_current(manifest) and not manifest_problems(manifest)
    before_feet = json.loads(json.dumps(manifest))
    del before_feet["training"]["variety_calibration"]["feet"]
    assert not cv.is_current(before_feet)
    d, m = copy_with_variety(model_dir, tmp_path, 0.0)
    assert default_variety(m) == 0.0
    by_default = generate(d, 1, 40, 8, 3, progress=False, smoothing=0)
    at_zero = generate(d, 1, 40, 8, 3, progress=False, smoothing=0, variety=0.0)
    from_noise = generate(d, 1, 40, 8, 3, progress=False, smoothing=0, variety=1.0)
    assert np.array_equal(by_default[0].data, at_zero[0].data)
    assert not np.array_equal(by_default[0].data, from_noise[0].data)
    del m["sampling"]["variety"]
    assert default_variety(m) == 1.0


def test_training_writes_the_smoothing_per_variety_and_sampling_reads_it_at_its_variety(setup, model_dir, tmp_path):  # noqa: F811
    from trainer.learn.smoothing import smoothing_for

    manifest, _, _ = setup
    rec, sampling = manifest["training"]["variety_calibration"], manifest["sampling"]
    table = sampling["smoothing_by_variety"]
    assert table == sorted([v, s] for v, _, s in rec["variety_coverage"])
    assert sampling["smoothing"] == dict(table)[sampling["variety"]] == smoothing_for(sampling, sampling["variety"])
    assert manifest["training"]["smoothing_calibration"]["variety"] == sampling["variety"]
    d, m = copy_with_variety(model_dir, tmp_path, 0.5)
    m["sampling"]["smoothing_by_variety"] = [[0.5, 0.0], [1.0, 4.0]]
    (d / "manifest.json").write_text(json.dumps(m))
    for v, sigma in ((0.5, 0.0), (0.75, 2.0), (1.0, 4.0)):
        by_table = generate(d, 1, 40, 8, 3, progress=False, variety=v)
        given = generate(d, 1, 40, 8, 3, progress=False, variety=v, smoothing=sigma)
        assert np.array_equal(by_table[0].data, given[0].data)
    assert not np.array_equal(generate(d, 1, 40, 8, 3, progress=False, variety=1.0, smoothing=0.0)[0].data,
                              generate(d, 1, 40, 8, 3, progress=False, variety=1.0)[0].data)


def test_sample_command_defaults_to_the_manifest_variety_and_says_so(model_dir, tmp_path, capsys):  # noqa: F811
    d, m = copy_with_variety(model_dir, tmp_path, 0.25)
    assert main(["sample", str(d), "--n", "1", "--steps", "5", "--out", str(tmp_path / "o")]) == 0
    assert "(variety 0.25, " in capsys.readouterr().out
    assert main(["sample", str(d), "--n", "1", "--mode", "ancestral", "--out", str(tmp_path / "a")]) == 0
    assert "(variety 1, " in capsys.readouterr().out  # ancestral sampling has no SDEdit start


def test_a_folder_without_clip_features_starts_from_noise_whatever_the_manifest_says(model_dir, tmp_path, capsys):  # noqa: F811
    d, m = copy_with_variety(model_dir, tmp_path, 0.5)
    (d / "clip.f32").unlink()
    assert not manifest_problems(m)
    a = generate(d, 1, 40, 8, 3, progress=False, smoothing=0)
    b = generate(d, 1, 40, 8, 3, progress=False, smoothing=0, variety=1.0)
    assert np.array_equal(a[0].data, b[0].data)
    assert main(["sample", str(d), "--n", "1", "--steps", "5", "--out", str(tmp_path / "o")]) == 0
    assert "(variety 1, " in capsys.readouterr().out


def test_calibrate_command_redoes_the_variety_when_its_settings_changed(model_dir, tmp_path, capsys):  # noqa: F811
    from trainer.evaluation.evaluate import ensure_calibrated
    from trainer.learn.calibrate import is_current

    d, m = copy_with_variety(model_dir, tmp_path, 0.0, keep=0.5)
    assert not is_current(m)
    ensure_calibrated(d)
    new, _ = load_model_dir(d)
    assert is_current(new) and new["training"]["variety_calibration"]["keep"] == cv.KEEP
    rec = new["training"]["variety_calibration"]
    assert new["sampling"]["variety"] == cv.choose(rec["variety_coverage"], rec["keep"], dict(rec["variety_skate"]))
    assert main(["calibrate", str(d)]) == 0
    out = capsys.readouterr().out
    assert "default variety " in out and "sampling.variety = " in out

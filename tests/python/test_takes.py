"""trainer/learn/takes.py: each motion keeps the most novel of its takes that show nearly as much of
the training clip as its best one, take j is drawn with take_seed, ties and unscorable motions keep
take 0, the calibration writes the takes and sampling (generate, the sample command, the
evaluation's sampler) uses them."""
import json
import shutil

import numpy as np
import pytest

from test_sample import model_dir  # noqa: F401  (the tiny trained model fixture)
from trainer.__main__ import main
from trainer.learn import takes as tk
from trainer.learn.manifest import load_model_dir
from trainer.learn.sample import generate
from trainer.contract.vectors_footlock import creature_motion
from trainer.motion.motion import Motion


def test_take_zero_is_the_seed_itself_and_the_others_differ():
    for seed in (0, 7, 2**32 - 1):
        seeds = [tk.take_seed(seed, j) for j in range(5)]
        assert seeds[0] == seed and len(set(seeds)) == 5 and all(0 <= s < 2**32 for s in seeds)
    assert tk.take_seed(1, 1) != tk.take_seed(2, 1)


def test_kept_takes_are_the_most_novel_contenders_and_the_lowest_take_on_a_tie():
    cover = np.array([[0.2, 0.5, -1.0, 1.0], [0.7, 0.5, -1.0, 0.84], [0.6, 0.4, -1.0, 0.86]])
    novelty = np.array([[9.0, 0.1, 5.0, 0.1], [0.3, 0.2, 6.0, 0.9], [0.3, 0.2, 7.0, 0.2]])
    assert tk.contenders(cover).tolist() == [[False, True, False, True], [True, True, False, False],
                                              [True, False, False, True]]
    assert tk.kept_takes(cover, novelty).tolist() == [1, 1, 0, 2]
    assert tk.kept_takes(cover, novelty, near=1.0).tolist() == [1, 1, 0, 0]  # near 1: the best coverage, novelty breaking ties


def test_take_novelty_is_zero_for_the_clip_and_grows_with_a_different_motion():
    clip = creature_motion(True, frames=60)
    step = creature_motion(False, frames=60)
    short = Motion(skeleton=clip.skeleton, data=clip.data[:20].copy(), frame_time=clip.frame_time)
    nov = tk.take_novelty(clip, [clip, step, short], 1)
    assert abs(nov[0]) < 1e-6 and nov[1] > 0.01 and nov[2] == -1.0


def test_take_coverage_scores_the_clip_one_and_a_short_motion_minus_one():
    clip = creature_motion(True, frames=60)
    short = Motion(skeleton=clip.skeleton, data=clip.data[:20].copy(), frame_time=clip.frame_time)
    half = Motion(skeleton=clip.skeleton, data=clip.data[30:].copy(), frame_time=clip.frame_time)
    c = tk.take_coverage(clip, [clip, short, half], 1)
    assert c[0] == 1.0 and c[1] == -1.0 and 0.0 < c[2] < 1.0
    assert (tk.take_coverage(short, [clip], 1) == -1.0).all()  # a clip shorter than the window scores nothing


def test_judge_takes_prepares_each_take_once_with_the_numbers_of_the_two_measures():
    clip = creature_motion(True, frames=60)
    step = creature_motion(False, frames=60)
    short = Motion(skeleton=clip.skeleton, data=clip.data[:20].copy(), frame_time=clip.frame_time)
    half = Motion(skeleton=clip.skeleton, data=clip.data[30:].copy(), frame_time=clip.frame_time)
    motions = [clip, step, short, half, step, clip]  # 2 takes of 3 motions, take-major
    kept, cover = tk.judge_takes(clip, motions, 2, 1)
    assert cover.ravel().tolist() == tk.take_coverage(clip, motions, 1).tolist()
    novelty = tk.take_novelty(clip, motions, 1).reshape(2, 3)
    assert kept.tolist() == tk.kept_takes(cover, novelty).tolist()
    prepared = tk.prepare_takes(clip, motions, 1)
    assert prepared.takes[2] is None and all(t is not None for k, t in enumerate(prepared.takes) if k != 2)
    assert tk.prepare_takes(short, motions, 1).reference is None  # a clip too short to compare with


def test_draw_best_keeps_each_motions_kept_take_and_says_so():
    clip = creature_motion(True, frames=60)
    still = creature_motion(False, frames=60)
    shifted = Motion(skeleton=clip.skeleton, data=np.roll(clip.data, 7, axis=0), frame_time=clip.frame_time)
    seen = []

    def draw(seed):  # motion 0: the clip only in take 2; motion 1: the clip in take 0, a shifted copy in take 1
        seen.append(seed)
        j = [tk.take_seed(5, k) for k in range(3)].index(seed)
        return [clip if j == 2 else still, [clip, shifted, still][j]]

    cover = tk.take_coverage(clip, [clip, shifted], 1)
    assert cover[1] >= tk.NEAR * cover[0]  # the shifted copy is a contender, and it is more novel than the clip
    kept, line = tk.draw_best(draw, 5, 3, clip, 1)
    assert seen == [tk.take_seed(5, j) for j in range(3)]
    assert kept[0] is clip and kept[1] is shifted
    assert "most novel of 3 takes" in line
    one, said = tk.draw_best(draw, 5, 1, clip, 1)
    assert one[0] is still and said == ""
    none, why = tk.draw_best(lambda s: [still], 5, 3, None, 1)
    assert none[0] is still and "no training clip" in why


def _with_takes(model_dir, tmp_path, takes):  # noqa: F811
    d = tmp_path / f"takes{takes}"
    shutil.copytree(model_dir, d)
    m = json.loads((d / "manifest.json").read_text())
    m["sampling"]["takes"] = takes
    (d / "manifest.json").write_text(json.dumps(m))
    return d


def test_the_calibration_writes_the_takes_it_chose_the_variety_with(model_dir):  # noqa: F811
    from trainer.learn import calibrate_variety as cv

    manifest, _ = load_model_dir(model_dir)
    assert manifest["sampling"]["takes"] == tk.TAKES == manifest["training"]["variety_calibration"]["takes"]
    old = json.loads(json.dumps(manifest))
    old["training"]["variety_calibration"]["takes"] = 1
    assert cv.is_current(manifest) and not cv.is_current(old)
    by_coverage = json.loads(json.dumps(manifest))  # calibrated when the best-covering take was kept
    del by_coverage["training"]["variety_calibration"]["take_choice"]
    assert not cv.is_current(by_coverage)


def test_generate_keeps_the_judged_take(model_dir, tmp_path):  # noqa: F811
    d = _with_takes(model_dir, tmp_path, 3)
    manifest, _ = load_model_dir(d)
    ref = tk.takes_reference(d, manifest)
    frames, seed = 60, 9
    each = [generate(d, 2, frames, 6, tk.take_seed(seed, j), progress=False, takes=1) for j in range(3)]
    keep, _ = tk.judge_takes(ref, [m for e in each for m in e], 3, int(manifest["features"]["up_axis"]))
    best = generate(d, 2, frames, 6, seed, progress=False)  # the manifest's 3 takes
    for b in range(2):
        np.testing.assert_array_equal(best[b].data, each[keep[b]][b].data)
    # one take is plain sampling (batch 1 against batch 2: onnxruntime's float round-off only)
    np.testing.assert_allclose(generate(d, 1, frames, 6, seed, progress=False, takes=1)[0].data, each[0][0].data, atol=1e-4)


def test_sample_command_takes_option(model_dir, tmp_path, capsys):  # noqa: F811
    d = _with_takes(model_dir, tmp_path, 2)
    assert main(["sample", str(d), "--n", "1", "--steps", "4", "--out", str(tmp_path / "o")]) == 0
    assert "kept the most novel of 2 takes of each motion" in capsys.readouterr().out
    assert main(["sample", str(d), "--n", "1", "--steps", "4", "--takes", "1", "--out", str(tmp_path / "p")]) == 0
    assert "takes of each motion" not in capsys.readouterr().out
    assert main(["sample", str(d), "--n", "1", "--takes", "0", "--out", str(tmp_path / "q")]) == 1
    assert "--takes must be at least 1" in capsys.readouterr().err
    assert main(["sample", str(d), "--n", "1", "--takes", "3", "--keep", "0:0.5@0", "--out", str(tmp_path / "r")]) == 1
    assert "directed generation" in capsys.readouterr().err

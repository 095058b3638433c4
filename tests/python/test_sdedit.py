"""trainer.learn.sdedit and sample's --variety: the SDEdit start from the noised clip, as the web does it."""
import json

import numpy as np
import pytest

from trainer.contract.vectors import VECTORS_DIR
from trainer.errors import UserError
from trainer.learn.manifest import load_model_dir
from trainer.learn.sample import OnnxNet, sample_features
from trainer.learn.sdedit import clip_offset, clip_window, start_windows, variety_step

DOC = json.loads((VECTORS_DIR / "sdedit.json").read_text())


def test_variety_maps_to_a_start_step_from_one_percent_of_T_to_pure_noise():
    assert variety_step(1.0, 1000) is None  # fully new: no clip involved
    assert variety_step(0.0, 1000) == 10  # 1 % of T
    assert variety_step(0.5, 1000) == 505  # round(10 + 989 * 0.5), halves up as in JavaScript
    assert variety_step(0.999, 1000) == 998
    assert variety_step(0.0, 7) == 1  # at least step 1
    steps = [variety_step(v, 1000) for v in np.linspace(0, 0.99, 12)]
    assert steps == sorted(steps)
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(UserError, match="variety is"):
            variety_step(bad, 1000)


def test_clip_windows_wrap_and_each_sample_draws_its_own_offset():
    z = np.arange(10.0).reshape(2, 5)
    assert clip_window(z, 7, 3).tolist() == [[3, 4, 0, 1, 2, 3, 4], [8, 9, 5, 6, 7, 8, 9]]
    w = start_windows(np.tile(np.arange(48.0), (3, 1)), 7, 4, 16)
    assert w.shape == (4, 3, 16) and len({int(w[b, 0, 0]) for b in range(4)}) > 1
    assert all(0 <= clip_offset(s, 48) < 48 for s in range(100))


def test_golden_vectors_of_the_rules():
    for T, want in DOC["variety_step"].items():
        assert [variety_step(v, int(T)) for v in DOC["varieties"]] == want
    for s, F, off in DOC["clip_offset"]:
        assert clip_offset(s, F) == off


def test_a_variety_run_of_the_tiny_model_matches_its_golden_vector():
    manifest, onnx = load_model_dir(VECTORS_DIR / "tiny")
    run = DOC["run"]
    z = sample_features(manifest, OnnxNet(onnx), run["batch"], run["frames"], run["ddim_steps"], run["seed"],
                        variety=run["variety"], clip=np.asarray(run["clip"]))
    assert np.abs(z - np.asarray(run["final"])).max() < 1e-4
    plain = sample_features(manifest, OnnxNet(onnx), run["batch"], run["frames"], run["ddim_steps"], run["seed"])
    assert np.abs(plain - z).max() > 1e-2  # the clip start changes the result
    with pytest.raises(UserError, match="lacks"):
        sample_features(manifest, OnnxNet(onnx), 1, 16, 5, 0, variety=0.5)
    with pytest.raises(UserError, match="needs --sampler ddim or dpmpp2m"):
        sample_features(manifest, OnnxNet(onnx), 1, 16, 5, 0, mode="ancestral", variety=0.5, clip=np.asarray(run["clip"]))

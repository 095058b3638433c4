"""trainer/learn/sample.py: the sample command and generate() on a tiny trained model."""
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trainer.__main__ import main
from trainer.motion.bvh import read_bvh
from trainer.errors import UserError
from trainer.learn.manifest import load_model_dir
from trainer.learn.rng import batch_noise
from trainer.learn.sample import generate, sample_features

from conftest import WALKER_CFG
from trainer.learn.config import TrainConfig

ROOT = Path(__file__).resolve().parents[2]
CFG = TrainConfig(**WALKER_CFG)  # the config of conftest's walker_model (test_calibrate* import it from here)


@pytest.fixture(scope="module")
def model_dir(walker_model) -> Path:
    return walker_model


def test_sample_command_writes_bvh_with_the_training_hierarchy(model_dir, tmp_path):
    out = tmp_path / "out"
    assert main(["sample", str(model_dir), "--n", "3", "--seconds", "1.5", "--steps", "8", "--seed", "4",
                 "--out", str(out)]) == 0
    files = sorted(out.glob("*.bvh"))
    assert [f.name for f in files] == ["sample_00.bvh", "sample_01.bvh", "sample_02.bvh"]
    clip = read_bvh(str(model_dir / "clip.bvh"))
    header = (model_dir / "clip.bvh").read_text().split("MOTION")[0]
    for f in files:
        m = read_bvh(str(f))
        assert f.read_text().split("MOTION")[0] == header
        assert m.num_frames == 45 and m.frame_time == pytest.approx(clip.frame_time)
        assert np.all(np.isfinite(m.data))


def test_generate_is_seeded_and_sample_b_does_not_depend_on_n(model_dir):
    a = generate(model_dir, 2, frames=20, steps=6, seed=11, progress=False)
    b = generate(model_dir, 3, frames=20, steps=6, seed=11, progress=False)
    c = generate(model_dir, 1, frames=20, steps=6, seed=12, progress=False)
    np.testing.assert_allclose(a[0].data, b[0].data, atol=1e-6)
    np.testing.assert_allclose(a[1].data, b[1].data, atol=1e-6)
    assert not np.allclose(a[0].data, a[1].data, atol=1e-3)
    assert not np.allclose(a[0].data, c[0].data, atol=1e-3)
    # default length: the training clip's; start at the origin (planar)
    d = generate(model_dir, 1, steps=4, progress=False)[0]
    assert d.num_frames == 60
    assert d.data[0, 0] == pytest.approx(0.0, abs=1e-9) and d.data[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_noise_comes_from_the_shared_rng(model_dir):
    manifest, _ = load_model_dir(model_dir)
    C = manifest["features"]["num_channels"]
    seen = []

    def net(x, t):
        seen.append((x.copy(), t.copy()))
        return np.zeros_like(x)

    z = sample_features(manifest, net, 2, 10, steps=3, seed=5)
    np.testing.assert_array_equal(seen[0][0], batch_noise(5, 0, 2, C, 10).astype(np.float32))
    assert [float(t[0]) for _, t in seen] == [999.0, 500.0, 0.0]
    np.testing.assert_array_equal(z, 0.0)  # eta = 0: the last step returns the net's x0
    seen.clear()
    sample_features(manifest, net, 1, 10, steps=3, seed=5, eta=1.0)
    assert len(seen) == 3


def test_ancestral_mode_and_length_checks(model_dir, tmp_path):
    manifest, _ = load_model_dir(model_dir)
    anc = generate(model_dir, 1, frames=8, seed=3, mode="ancestral", progress=False)[0]
    ddim = generate(model_dir, 1, frames=8, seed=3, steps=10, progress=False)[0]
    assert anc.num_frames == 8 and np.all(np.isfinite(anc.data))
    assert not np.allclose(anc.data, ddim.data, atol=1e-3)
    with pytest.raises(UserError, match="at least 3"):
        generate(model_dir, 1, frames=2, progress=False)
    with pytest.raises(UserError, match="no manifest.json"):
        generate(tmp_path, 1, progress=False)


def test_sampling_never_imports_torch(model_dir):
    code = ("import sys; from trainer.learn.sample import generate; "
            f"generate({str(model_dir)!r}, 1, frames=12, steps=3, progress=False); "
            "assert 'torch' not in sys.modules, 'torch was imported'")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_variety_zero_stays_near_the_clip_and_one_is_the_plain_sampler(model_dir, tmp_path):
    """--variety 1 is the usual start from noise; 0 starts from the clip's windows noised to 1 % of
    T (seen through a net that returns its input); out-of-range values are refused in one line."""
    from trainer.learn.sample import clip_features

    manifest, _ = load_model_dir(model_dir)
    clip = clip_features(model_dir, manifest)
    assert clip is not None and clip.shape == (manifest["features"]["num_channels"], manifest["training"]["clip_frames"])
    plain = generate(model_dir, 2, 40, 8, 3, progress=False, smoothing=0)
    same = generate(model_dir, 2, 40, 8, 3, progress=False, smoothing=0, variety=1.0)
    assert all(np.array_equal(a.data, b.data) for a, b in zip(plain, same))
    # A stand-in net that calls the noisy motion clean: the result is where sampling started from.
    manifest, _ = load_model_dir(model_dir)
    identity = lambda x, t: x.astype(np.float32)  # noqa: E731
    z_near = sample_features(manifest, identity, 2, 40, 8, 3, variety=0.0, clip=clip)
    z_plain = sample_features(manifest, identity, 2, 40, 8, 3)

    def nearest(z):  # mean distance of each frame's normalized features to the nearest clip frame
        d = ((z.transpose(0, 2, 1)[:, :, None, :] - clip.T[None, None]) ** 2).sum(-1)
        return float(np.sqrt(d.min(axis=2)).mean())

    assert nearest(z_near) < 0.1 * nearest(z_plain)
    out = tmp_path / "v"
    assert main(["sample", str(model_dir), "--n", "1", "--steps", "5", "--variety", "0.3", "--out", str(out)]) == 0
    assert (out / "sample_00.bvh").is_file()
    r = subprocess.run([sys.executable, "-m", "trainer", "sample", str(model_dir), "--variety", "1.5", "--out", str(tmp_path / "w")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 1 and "--variety is 1.5, expected a number from 0 to 1" in r.stderr and "Traceback" not in r.stderr


def test_sampler_and_steps_default_to_the_models_calibrated_ones(model_dir, tmp_path, capsys):
    """--sampler/--steps left out: the manifest's sampling.sampler and sampling.steps (calibrated
    by trainer.learn.calibrate_steps when the folder was written); --sampler ddim alone is the
    50-step reference; dpmpp2m from an SDEdit start is seeded like the others."""
    from trainer.learn.sample import default_sampler

    assert default_sampler({"sampling": {"sampler": "dpmpp2m", "steps": 8}}) == ("dpmpp2m", 8)
    assert default_sampler({"sampling": {"sampler": "dpmpp2m", "steps": 8}}, "ddim") == ("ddim", 50)
    assert default_sampler({"sampling": {"sampler": "dpmpp2m", "steps": 8}}, None, 12) == ("dpmpp2m", 12)
    assert default_sampler({"sampling": {"steps": 50}}) == ("ddim", 50)
    distilled = {"model": {"student": {"file": "student.onnx", "steps": 6}},
                 "sampling": {"sampler": "distilled", "steps": 6, "solver": {"sampler": "dpmpp2m", "steps": 15}}}
    assert default_sampler(distilled) == ("distilled", 6)
    assert default_sampler(distilled, "dpmpp2m") == ("dpmpp2m", 15)  # the solver's calibrated count, not 50
    assert default_sampler(distilled, "ddim") == ("ddim", 50)
    assert default_sampler(distilled, None, 12) == ("dpmpp2m", 12)
    manifest, _ = load_model_dir(model_dir)
    sampler, steps = manifest["sampling"]["sampler"], manifest["sampling"]["steps"]
    assert sampler in ("dpmpp2m", "ddim") and manifest["training"]["steps_calibration"]["seeds"] == [101, 102]
    assert main(["sample", str(model_dir), "--n", "1", "--seconds", "1", "--out", str(tmp_path / "a")]) == 0
    assert f"{sampler}, {steps} steps)" in capsys.readouterr().out
    assert main(["sample", str(model_dir), "--n", "1", "--seconds", "1", "--sampler", "ddim", "--out", str(tmp_path / "b")]) == 0
    assert "ddim, 50 steps)" in capsys.readouterr().out
    a = generate(model_dir, 2, 30, 6, 4, mode="dpmpp2m", variety=0.5, progress=False)
    b = generate(model_dir, 2, 30, 6, 4, mode="dpmpp2m", variety=0.5, progress=False)
    c = generate(model_dir, 2, 30, 6, 4, mode="ddim", variety=0.5, progress=False)
    assert all(np.array_equal(x.data, y.data) for x, y in zip(a, b))
    assert not np.allclose(a[0].data, c[0].data)

"""The sample command checks every option and the model folder before any work: each bad one is
exit status 1, one line without a traceback, and no file written (trainer/learn/sample_checks.py)."""
import json
import math
import shutil
from pathlib import Path

import onnx
import pytest

from trainer.__main__ import main
from trainer.learn.manifest import MAX_VALUES, model_io_problems

TINY = Path(__file__).resolve().parents[2] / "shared" / "vectors" / "tiny"


@pytest.fixture
def model(tmp_path) -> Path:
    d = tmp_path / "model"
    shutil.copytree(TINY, d)
    return d


def _edit(model: Path, change) -> None:
    m = json.loads((model / "manifest.json").read_text())
    change(m)
    (model / "manifest.json").write_text(json.dumps(m))  # NaN is written as the bare word, as Python reads it


def _refused(capsys, model: Path, out: Path, *extra: str) -> str:
    assert main(["sample", str(model), "--n", "2", "--out", str(out), *extra]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    assert not out.exists()
    return err


def test_the_tiny_model_samples(model, tmp_path):
    assert main(["sample", str(model), "--n", "2", "--steps", "4", "--out", str(tmp_path / "s")]) == 0
    assert len(list((tmp_path / "s").glob("*.bvh"))) == 2


@pytest.mark.parametrize("content", [b"", b"garbage, not a protobuf", "truncated"])
def test_an_empty_garbage_or_truncated_model_onnx_is_one_line(model, tmp_path, capsys, content):
    data = (model / "model.onnx").read_bytes()
    (model / "model.onnx").write_bytes(data[: len(data) // 2] if content == "truncated" else content)
    assert "not a model onnxruntime can load" in _refused(capsys, model, tmp_path / "s")


def test_a_model_whose_channels_disagree_with_the_manifest_is_one_line(model, tmp_path, capsys):
    from trainer.learn.config import TrainConfig
    from trainer.learn.diffusion import Diffusion
    from trainer.learn.export import export_onnx
    from trainer.learn.model import Denoiser

    m = json.loads((model / "manifest.json").read_text())
    C, cfg = m["features"]["num_channels"], TrainConfig.from_json(m["training"]["config"])
    other = Denoiser(C + 3, cfg, Diffusion(cfg.schedule, cfg.timesteps).alphas_cumprod)  # another clip's model
    (model / "model.onnx").write_bytes(export_onnx(other, C + 3, cfg)[0])
    err = _refused(capsys, model, tmp_path / "s")
    assert f"the manifest says {C} feature channels, the model's input x has {C + 3}" in err


def test_model_io_problems_names_inputs_outputs_and_shapes_as_the_web_does():
    m = json.loads((TINY / "manifest.json").read_text())
    C = m["features"]["num_channels"]
    assert model_io_problems(m, ["x", "t"], ["x0"], [["B", C, "T"], ["B"]]) == []
    assert model_io_problems(m, ["x"], ["y"]) == [
        "the manifest names the model inputs x, t, the model's are x",
        "the manifest names the model outputs x0, the model's are y"]
    assert model_io_problems(m, ["x", "t"], ["x0"], [["B", C, "T", 1], ["B"]]) == [
        f'the manifest says input x has 3 dimensions ["B",{C},"T"], the model\'s has 4 ["B",{C},"T",1]']


@pytest.mark.parametrize("flag,value,expected", [
    ("--seconds", "nan", "--seconds is nan, expected a finite number > 0"),
    ("--seconds", "inf", "--seconds is inf, expected a finite number > 0"),
    ("--seconds", "0", "--seconds is 0, expected a finite number > 0"),
    ("--smoothing", "nan", "--smoothing is nan"),
    ("--eta", "-1", "--eta is -1"),
    ("--steps", "5000", "--steps is 5000; this model's diffusion has"),
    ("--seconds", "100000", "values, more than the 8 million that sampling works with"),
])
def test_bad_options_are_one_line(model, tmp_path, capsys, flag, value, expected):
    assert expected in _refused(capsys, model, tmp_path / "s", flag, value)


def test_batch_times_frames_times_channels_is_capped(model, tmp_path, capsys):
    m = json.loads((model / "manifest.json").read_text())
    C, F = m["features"]["num_channels"], m["training"]["clip_frames"]
    n = MAX_VALUES // (F * C) + 1
    assert main(["sample", str(model), "--n", str(n), "--out", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert f"ask for at most {n - 1} of this length" in err and not (tmp_path / "s").exists()


def test_an_unwritable_out_is_one_line(model, tmp_path, capsys):
    file = tmp_path / "f"
    file.write_text("x")
    assert "cannot write there" in _refused(capsys, model, file / "s")
    assert main(["sample", str(model), "--out", str(file)]) == 1
    assert "is a file, expected a folder" in capsys.readouterr().err and file.read_text() == "x"
    assert "cannot write there" in _refused(capsys, model, Path("/proc/herd-test/s"))


@pytest.mark.parametrize("change,expected", [
    (lambda m: m["normalization"]["std"].__setitem__(0, math.nan), "normalization/std/0: is nan, expected a finite number > 0"),
    (lambda m: m["normalization"]["mean"].__setitem__(1, math.inf), "normalization/mean/1: is inf"),
    (lambda m: m["features"]["static_positions"].append([99, 1, 0.5]), "static_positions/0: is joint 99, axis 1"),
    (lambda m: m["features"]["static_positions"].append([1, 3, 0.5]), "static_positions/0: is joint 1, axis 3"),
    (lambda m: next(s for s in m["features"]["slices"] if s["kind"] == "rotation").__setitem__("joint", None),
     "joint is None, a rotation slice needs a joint from 1 to"),
])
def test_a_manifest_that_cannot_decode_is_one_line(model, tmp_path, capsys, change, expected):
    _edit(model, change)
    assert expected in _refused(capsys, model, tmp_path / "s")


def test_respaced_steps_above_t_are_refused_as_in_the_web():
    from trainer.learn.diffusion import respaced_timesteps

    assert respaced_timesteps(10, 10) == list(range(10))
    with pytest.raises(ValueError, match="expected a whole number from 1 to T = 10"):
        respaced_timesteps(10, 11)

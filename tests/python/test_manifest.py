"""manifest.json: schema validation, the cross-field rules, and registration in the site's index."""
import copy
import json
from pathlib import Path

import pytest

from trainer.learn import manifest as mf
from trainer.errors import UserError

TINY = Path(__file__).resolve().parents[2] / "shared" / "vectors" / "tiny"


@pytest.fixture
def manifest() -> dict:
    return json.loads((TINY / "manifest.json").read_text())


def test_committed_manifests_are_valid(manifest):
    assert mf.manifest_problems(manifest) == []
    for path in (mf.MODELS_DIR).glob("*/manifest.json"):
        assert mf.manifest_problems(json.loads(path.read_text())) == [], path


@pytest.mark.parametrize("edit, expected", [
    (lambda m: m.pop("skeleton"), "'skeleton' is a required property"),
    (lambda m: m["features"].__setitem__("num_channels", m["features"]["num_channels"] + 6), "features/num_channels: is"),
    (lambda m: m["normalization"]["mean"].pop(), "normalization/mean: has"),
    (lambda m: m["skeleton"]["parents"].__setitem__(1, 3), "skeleton/parents/1: is 3"),
    (lambda m: m["model"]["inputs"][0]["shape"].__setitem__(1, 250), "model/x: shape is"),
    (lambda m: m["diffusion"].__setitem__("schedule", "sigmoid"), "diffusion/schedule"),
    (lambda m: m["skeleton"]["end_sites"].append({"parent": 99, "offset": [0, 0, 0]}), "end_sites/1/parent: is 99"),
    (lambda m: m["sampling"].__setitem__("smoothing_by_variety", [[0.9, 1.0], [0.5, 0.0]]),
     "sampling/smoothing_by_variety/1: variety 0.5 after 0.9"),
    (lambda m: m["sampling"].__setitem__("smoothing_by_variety", [[1.5, 1.0]]), "sampling/smoothing_by_variety/0/0"),
])
def test_each_problem_names_the_field(manifest, edit, expected):
    m = copy.deepcopy(manifest)
    edit(m)
    problems = mf.manifest_problems(m)
    assert any(expected in p for p in problems), problems
    with pytest.raises(UserError, match="manifest.json"):
        mf.validate_manifest(m)


def test_load_model_dir_names_missing_files(tmp_path, manifest):
    with pytest.raises(UserError, match="no manifest.json"):
        mf.load_model_dir(tmp_path)
    (tmp_path / "manifest.json").write_text("{\n  \"format\": ")
    with pytest.raises(UserError, match=r"manifest.json:2:\d+: not valid JSON"):
        mf.load_model_dir(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="does not exist"):
        mf.load_model_dir(tmp_path)
    (tmp_path / "model.onnx").write_bytes((TINY / "model.onnx").read_bytes())
    m, onnx_path = mf.load_model_dir(tmp_path)
    assert onnx_path == tmp_path / m["model"]["file"]


def test_register_model_only_under_the_site(tmp_path, manifest, monkeypatch):
    assert mf.register_model(tmp_path / "elsewhere", manifest) is None
    models = tmp_path / "models"
    monkeypatch.setattr(mf, "MODELS_DIR", models)
    idx = mf.register_model(models / "a", manifest)
    mf.register_model(models / "b", dict(manifest, name="b"))
    mf.register_model(models / "a", manifest)  # again: updated, not duplicated
    index = json.loads(idx.read_text())
    assert sorted(e["path"] for e in index["models"]) == ["a", "b"]
    assert index["default"] == "a"


HOSTILE = json.loads((Path(__file__).resolve().parents[1] / "hostile-manifests.json").read_text())["cases"]


def apply_edits(m: dict, edits: list) -> dict:
    """tests/hostile-manifests.json's edits: the value set at each path ("-" appends)."""
    for path, value in edits:
        *keys, last = path.split("/")
        node = m
        for k in keys:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if last == "-":
            node.append(value)
        elif isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return m


@pytest.mark.parametrize("case", HOSTILE, ids=[c["name"] for c in HOSTILE])
def test_hostile_manifests_are_refused_naming_the_field(manifest, case):
    problems = mf.manifest_problems(apply_edits(copy.deepcopy(manifest), case["edits"]))
    assert any(p.startswith(case["field"]) for p in problems), problems


def test_the_trainers_caps_are_the_schemas():
    from trainer.learn import clip

    assert (clip.MAX_CLIP_FRAMES, clip.MAX_JOINTS, clip.MAX_FRAME_TIME, clip.MAX_RECEPTIVE_FIELD) == (2000, 1000, 10, 4096)
    assert mf.schema_limit("diffusion", "timesteps", "maximum") == 10000 and mf.MAX_VALUES == 8_000_000

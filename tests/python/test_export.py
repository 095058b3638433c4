"""trainer/learn/export.py: onnxruntime matches torch, dynamic B and T, plain ops, one deterministic file."""
import dataclasses
import json

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from trainer.learn.config import TrainConfig
from trainer.learn.export import OPSET, export_onnx
from trainer.learn.model import Denoiser, receptive_field
from trainer.contract.vectors_sampler import write

CFG = TrainConfig(depth=3, width=24, kernel=5, time_dim=16)
ALLOWED = {"Conv", "Pad", "Gemm", "MatMul", "Add", "Sub", "Mul", "Div", "ReduceMean", "Sqrt", "Erf", "Sigmoid", "Sin", "Cos",
           "Exp", "Concat", "Constant", "Reshape", "Unsqueeze", "Cast", "Identity", "Slice", "Transpose",
           "ConstantOfShape", "Shape", "Gather", "Squeeze", "Expand", "Range", "Clip"}


@pytest.fixture(scope="module")
def exported():
    torch.manual_seed(0)
    net = Denoiser(13, CFG).eval()
    with torch.no_grad():  # non-trivial norms and layer scales
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    data, model = export_onnx(net, 13, CFG)
    return net, data, model


@pytest.mark.parametrize("B", [1, 4])
@pytest.mark.parametrize("T", [17, 64, 301])
def test_onnxruntime_matches_torch(exported, B, T):
    net, data, _ = exported
    sess = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    g = np.random.default_rng(T + B)
    x = g.standard_normal((B, 13, T)).astype(np.float32)
    t = g.integers(0, 1000, B).astype(np.float32)
    (y,) = sess.run(["x0"], {"x": x, "t": t})
    with torch.no_grad():
        want = net(torch.from_numpy(x), torch.from_numpy(t)).numpy()
    assert y.shape == (B, 13, T)
    np.testing.assert_allclose(y, want, atol=1e-4, rtol=0)


def test_graph_is_one_file_with_plain_ops_and_dynamic_axes(exported):
    _, data, model = exported
    m = onnx.load_from_string(data)
    onnx.checker.check_model(m)
    assert m.opset_import[0].version == OPSET == 18
    assert {n.op_type for n in m.graph.node} <= ALLOWED
    # only the depthwise convolutions are Conv nodes; the pointwise layers are MatMul (faster in WASM)
    assert sum(n.op_type == "Conv" for n in m.graph.node) == CFG.depth
    assert not any(i.data_location == onnx.TensorProto.EXTERNAL for i in m.graph.initializer)
    dims = lambda v: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]  # noqa: E731
    assert [i.name for i in m.graph.input] == ["x", "t"] and [o.name for o in m.graph.output] == ["x0"]
    assert dims(m.graph.input[0]) == ["B", 13, "T"] and dims(m.graph.input[1]) == ["B"]
    assert dims(m.graph.output[0]) == ["B", 13, "T"]
    pads = [n for n in m.graph.node if n.op_type == "Pad"]
    assert pads and all(a.s == b"edge" for n in pads for a in n.attribute if a.name == "mode")
    assert model["inputs"][0]["shape"] == ["B", 13, "T"] and model["outputs"][0]["shape"] == ["B", 13, "T"]
    assert model["receptive_field"] == receptive_field(CFG) == 13 and model["opset"] == 18
    assert model["parameters"] == sum(p.numel() for p in exported[0].parameters())


def test_export_is_deterministic(exported):
    net, data, _ = exported
    again, _ = export_onnx(net, 13, CFG)
    assert again == data
    other = Denoiser(13, dataclasses.replace(CFG, width=16))
    assert export_onnx(other, 13, dataclasses.replace(CFG, width=16))[0] != data


def test_sampler_vectors_are_deterministic_small_and_onnx_reproduces_them(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    files_a, files_b = write(a), write(b)
    for fa, fb in zip(files_a, files_b):
        assert fa.read_bytes() == fb.read_bytes(), fa.name
    assert (a / "tiny" / "model.onnx").stat().st_size < 300_000 and (a / "sampler.json").stat().st_size < 1_000_000
    doc = json.loads((a / "sampler.json").read_text())
    run = doc["run"]
    sess = ort.InferenceSession(str(a / "tiny" / "model.onnx"), providers=["CPUExecutionProvider"])
    x = np.array(run["initial_noise"], dtype=np.float32)
    for step in run["ddim_first_steps"]:
        (x0,) = sess.run(["x0"], {"x": x, "t": np.full(run["batch"], step["t"], np.float32)})
        np.testing.assert_allclose(x0, step["x0"], atol=1e-5)
        x = np.array(step["x_next"], dtype=np.float32)
    assert doc["respaced_timesteps"]["K5"] == [0, 250, 500, 749, 999]
    assert doc["rng"]["0"]["uniform"][0] == pytest.approx(1144304738 / 2**32, abs=0)


def test_skip_parametrisation_exports_and_keeps_x_at_low_noise():
    cfg = dataclasses.replace(CFG, skip=True)
    torch.manual_seed(2)
    net = Denoiser(6, cfg).eval()
    data, _ = export_onnx(net, 6, cfg)
    sess = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).standard_normal((2, 6, 17)).astype(np.float32)
    t = np.array([0.0, 700.0], dtype=np.float32)
    (y,) = sess.run(["x0"], {"x": x, "t": t})
    with torch.no_grad():
        want = net(torch.from_numpy(x), torch.from_numpy(t)).numpy()
    np.testing.assert_allclose(y, want, atol=1e-4)
    assert np.abs(y[0] - x[0]).max() < 0.05  # t = 0: sqrt(ab) ~ 1, sqrt(1 - ab) ~ 0.006

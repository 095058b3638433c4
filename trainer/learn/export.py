"""ONNX export of the denoiser: one self-contained file for onnxruntime-web (WASM).

Graph: inputs x float32 (B, C, T) and t float32 (B,), output x0 float32 (B, C, T); B and T are
dynamic. Opset 18, the TorchScript exporter (deterministic bytes for the same weights), weights
inline (no external .data file). The ops are plain ones every onnxruntime backend has: Conv,
Pad (edge), Gemm/MatMul, Add, Mul, Sub, Div, ReduceMean, Sqrt, Sigmoid (SiLU; Erf for GELU), Sin, Cos, Exp, Concat,
Cast + Clip + Gather (the schedule lookup of the skip parametrisation).
"""
from __future__ import annotations

import copy
import io
import warnings

from .config import TrainConfig

OPSET = 18


def export_onnx(net, channels: int, cfg: TrainConfig) -> tuple[bytes, dict]:
    """(model.onnx bytes, the manifest's "model" section) for a Denoiser with `channels` features."""
    import onnx
    import torch

    from .model import count_parameters, min_frames, receptive_field

    net = copy.deepcopy(net).to("cpu").eval()
    x = torch.zeros(2, channels, 32)
    t = torch.zeros(2)
    buf = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(net, (x, t), buf, dynamo=False, opset_version=OPSET, input_names=["x", "t"],
                          output_names=["x0"], do_constant_folding=True,
                          dynamic_axes={"x": {0: "B", 2: "T"}, "t": {0: "B"}, "x0": {0: "B", 2: "T"}})
    graph = onnx.load_from_string(buf.getvalue())
    out_dims = graph.graph.output[0].type.tensor_type.shape.dim  # the exporter leaves C symbolic here
    for d, v in zip(out_dims, ["B", channels, "T"]):
        d.Clear()
        if isinstance(v, str):
            d.dim_param = v
        else:
            d.dim_value = v
    onnx.checker.check_model(graph)
    model = {
        "file": "model.onnx",
        "inputs": [{"name": "x", "dtype": "float32", "shape": ["B", channels, "T"]},
                   {"name": "t", "dtype": "float32", "shape": ["B"]}],
        "outputs": [{"name": "x0", "dtype": "float32", "shape": ["B", channels, "T"]}],
        "receptive_field": receptive_field(cfg),
        "min_frames": min_frames(cfg),
        "parameters": count_parameters(net),
        "opset": OPSET,
        "timestep_input": "the step index t = 0..T-1 as float32, not scaled",
    }
    return graph.SerializeToString(), model

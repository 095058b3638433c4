"""A model folder's network back in torch: the Denoiser of manifest.training.config with the
weights read out of model.onnx, checked against onnxruntime.

A folder made by `train` also holds checkpoint.pt, but a folder someone was given (the bundled
spider, a model dropped into the site) has only manifest.json + model.onnx. Distilling a
few-step student (trainer.learn.distill) needs the teacher's weights in torch; this reads them
from the ONNX graph the exporter (trainer.learn.export) wrote:
- named initializers are the state_dict's own names (time_mlp.0.weight, blocks.3.gamma, ...);
- the kernel-1 convolutions, exported as MatMul + Add, come out as anonymous initializers
  (onnx::MatMul_445 (out, in), onnx::Add_446 (out, 1)) in the order the forward pass uses them:
  the stem, each block's pw1 then pw2, the head. They are matched in that order, by shape.
Then both networks run on the same random input; a difference above 1e-4 (relative to the
output's size) is an error naming the file, so a graph this reader misunderstood never trains.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import UserError
from .config import TrainConfig

TOLERANCE = 1e-4  # largest |torch - onnxruntime| / max|onnxruntime| accepted


def pointwise_names(depth: int) -> list[str]:
    """The kernel-1 convolutions in the order the forward pass (and so the ONNX graph) uses them."""
    names = ["stem"]
    for i in range(depth):
        names += [f"blocks.{i}.pw1", f"blocks.{i}.pw2"]
    return names + ["head"]


def denoiser_from_onnx(manifest: dict, onnx_path: str | Path, check: bool = True):
    """(Denoiser in eval mode, TrainConfig) for the model folder of `manifest` whose graph is
    onnx_path. check: compare with onnxruntime on one random (2, C, 40) input at two steps."""
    import onnx
    import torch

    from .diffusion import Diffusion
    from .model import Denoiser

    cfg = TrainConfig.from_json(manifest["training"]["config"])
    C = int(manifest["features"]["num_channels"])
    diff = Diffusion.from_json(manifest["diffusion"])
    net = Denoiser(C, cfg, diff.alphas_cumprod)
    state = net.state_dict()
    graph = onnx.load(str(onnx_path))
    named, anonymous = {}, []
    for init in graph.graph.initializer:
        arr = onnx.numpy_helper.to_array(init)
        (named.__setitem__(init.name, arr) if init.name in state else anonymous.append((init.name, arr)))
    weights = [a for n, a in anonymous if n.startswith("onnx::MatMul") or n.startswith("onnx::Add")]
    new = {k: torch.as_tensor(v.copy()) for k, v in named.items()}
    pairs = pointwise_names(cfg.depth)
    if len(weights) != 2 * len(pairs):
        raise UserError(f"{onnx_path}: expected {2 * len(pairs)} unnamed MatMul/Add weights for a depth-{cfg.depth} "
                        f"network, found {len(weights)}; not a graph trainer.learn.export wrote")
    for k, name in enumerate(pairs):
        w, b = weights[2 * k], weights[2 * k + 1]
        want_w, want_b = state[f"{name}.weight"].shape, state[f"{name}.bias"].shape
        if w.shape != tuple(want_w[:2]) or b.size != want_b[0]:
            raise UserError(f"{onnx_path}: weight {k} for {name} has shape {w.shape}/{b.shape}, "
                            f"the config's network wants {tuple(want_w)}/{tuple(want_b)}")
        new[f"{name}.weight"] = torch.as_tensor(w.copy()).reshape(want_w)
        new[f"{name}.bias"] = torch.as_tensor(b.copy()).reshape(want_b)
    missing = sorted(set(state) - set(new))
    if missing:
        raise UserError(f"{onnx_path}: no weights for {', '.join(missing[:5])} in the graph")
    net.load_state_dict(new)
    net.eval()
    if check:
        check_against_onnx(net, onnx_path, C)
    return net, cfg


def check_against_onnx(net, onnx_path: str | Path, channels: int, frames: int = 40) -> float:
    """Largest relative difference of net and onnxruntime on one seeded input; UserError above TOLERANCE."""
    import torch

    from .sample import OnnxNet

    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, channels, frames)).astype(np.float32)
    t = np.array([37.0, 812.0], dtype=np.float32)
    want = OnnxNet(onnx_path)(x, t)
    with torch.no_grad():
        got = net(torch.from_numpy(x), torch.from_numpy(t)).numpy()
    err = float(np.abs(got - want).max() / max(1e-12, np.abs(want).max()))
    if not err <= TOLERANCE:
        raise UserError(f"{onnx_path}: the weights read back give outputs {err:.2e} away from onnxruntime's "
                        f"(tolerance {TOLERANCE:g}); not a graph trainer.learn.export wrote")
    return err

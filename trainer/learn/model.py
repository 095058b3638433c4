"""The denoiser: a ConvNeXt over TIME that predicts the clean motion x0 from a noised x_t and t.

In the style of SinFusion's NextNet, but 1-D: the motion's feature channels are the conv
channels and the convolutions run along the frames. Every block is

    h -> replicate-pad -> depthwise conv over time (kernel k) -> + timestep embedding
      -> LayerNorm over channels (per frame) -> pointwise W -> e*W -> activation -> e*W -> W -> * gamma -> + h

The pointwise layers are stored as Conv1d(k=1) but applied as W @ h + b (ONNX MatMul + Add), which
onnxruntime-web's WASM backend runs faster than a 1x1 Conv. The activation (cfg.activation) is
SiLU by default, as in OpenAI's improved-diffusion: the erf of the exact GELU is not vectorised in
WASM. The timings of both choices: docs/benchmarks.md, "Web (browser): notes" and "Network
variants" (scripts/bench_network.py).

Two spellings of one function: the ONNX export (torch.onnx.is_in_onnx_export()) traces the ops
above on (B, W, T); eager torch (training, and any torch evaluation) runs the per-frame norm and
MLP with torch's fused layer_norm and one matrix product over all B * T frames on (B, T, W), which
makes a training step about 1.3x faster on CPU (docs/benchmarks.md, "A cheaper training step").
The weights are the same; tests/python/test_model.py checks that both give the same output and
gradients.

The normalisation is per frame (over channels only), never over time, so one output frame
depends on exactly `receptive_field(cfg) = depth * (kernel - 1) + 1` input frames: a single
example model gets its diversity from a receptive field much shorter than the clip.

Padding: "replicate" (ONNX Pad mode "edge"). Zero padding would show the network the mean pose
(0 in normalised space) past the ends, a pose that never occurs and which the model then learns
to blend into at the boundaries; reflect padding plays time backwards (feet sliding backwards)
and needs T > pad. Replicate holds the first/last pose, is defined for any T >= 1, and keeps the
output length equal to the input length.

Drop path (cfg.drop_path): while training, a block's residual branch is dropped for a crop with
that probability and kept ones are scaled by 1 / (1 - p) (ConvNeXt's stochastic depth). In eval
mode, i.e. in sampling and in the exported graph, every block runs: the ONNX is unchanged. By
default (-1) the probability follows the clip's length in receptive fields (drop_path_for): a clip
many receptive fields long gives the network many windows to memorise one by one, and dropping
blocks makes it generalise across them (more global diversity); a clip only a few receptive fields
long has few windows, and dropping blocks then costs coverage.

Output parametrisation: by default the head predicts x0 directly. cfg.skip = True instead uses
x0 = sqrt(ab_t) x_t + sqrt(1 - ab_t) F(x_t, t) (v-prediction written as x0; ab_t looked up from the
schedule inside the graph). It is off by default because it trains worse here (docs/quality.md, "The first round"): F
then has to carry the noise itself through the W-wide body, and C > W for most skeletons (crab:
C = 340, W = 96). Direct x0 prediction through the bottleneck projects every output onto the
low-dimensional motion the clip spans.

Shapes: x (B, C, T) float32 normalised features, t (B,) float32 step index 0..T_steps-1 (not
scaled) -> x0 (B, C, T).
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .config import TrainConfig


def receptive_field(cfg: TrainConfig) -> int:
    """Input frames one output frame depends on (stem and head are pointwise); cfg resolved."""
    if cfg.kernel < 1:
        raise ValueError("cfg.kernel is 0 (auto): use cfg.resolved(clip_frames, repetition) first")
    return cfg.temporal_block_count() * (cfg.kernel - 1) + 1


# The automatic drop path, fitted on the four evaluation clips (docs/quality.md, section 8): the crab
# (4.5 receptive fields long) and the walk (7.0) lost coverage at 0.3; the chicken (15.5) met the goal
# on every seed at 0.26 (at 0 not on seed 2); the kick (27.5) reached GenMM's global diversity only
# from 0.6.
DROP_PATH_FREE_VIEWS = 7.0  # clip lengths, in receptive fields, that get no drop path
DROP_PATH_PER_VIEW = 0.03   # drop probability added per receptive field beyond those
DROP_PATH_MAX = 0.7         # at most this (0.7 still met the goal on the kick; 0.8+ untested)


def drop_path_for(clip_frames: int, rf: int) -> float:
    """cfg.drop_path -1 (auto) for a clip of `clip_frames` frames and a receptive field of `rf`
    frames: 0.03 * (clip_frames / rf - 7), clipped to [0, 0.7] and rounded to 0.01."""
    views = clip_frames / max(1, rf)
    p = DROP_PATH_PER_VIEW * (views - DROP_PATH_FREE_VIEWS)
    return round(min(DROP_PATH_MAX, max(0.0, p)), 2)


def min_frames(cfg: TrainConfig) -> int:
    """Shortest motion the model may be asked for (and the shortest clip it trains on): a frame
    must see at least one full side of its receptive field of real frames, else every output is
    mostly padding and the model has nothing to vary."""
    return max(2, receptive_field(cfg) // 2 + 1)


def timestep_embedding(t: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """(B,) float step index -> (B, dim) sinusoidal embedding [cos(t f_i), sin(t f_i)]."""
    half = dim // 2
    dtype = t.dtype if t.is_floating_point() else torch.float32
    freqs = torch.exp(torch.arange(half, dtype=dtype, device=t.device) * (-math.log(max_period) / half))
    args = t[:, None].to(dtype) * freqs[None]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=1)


class ChannelNorm(nn.Module):
    """LayerNorm over the channel axis of (B, W, T), independently per frame. Written out (mean,
    variance, sqrt, div) so the ONNX graph uses only ReduceMean/Sub/Mul/Sqrt/Div."""

    def __init__(self, width: int, eps: float = 1e-5):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(width, 1))
        self.bias = nn.Parameter(torch.zeros(width, 1))
        self.eps = eps

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        """The written-out ops the ONNX export traces; eager torch calls frames_last instead."""
        mu = h.mean(dim=1, keepdim=True)
        d = h - mu
        var = (d * d).mean(dim=1, keepdim=True)
        return d / torch.sqrt(var + self.eps) * self.weight + self.bias

    def frames_last(self, h: torch.Tensor) -> torch.Tensor:
        """The same normalisation of (B, T, W), over the last axis, as torch's fused layer_norm."""
        return F.layer_norm(h, (h.shape[-1],), self.weight[:, 0], self.bias[:, 0], self.eps)


ACTIVATIONS = {"silu": nn.SiLU, "gelu": nn.GELU, "gelu_tanh": lambda: nn.GELU(approximate="tanh")}  # name -> module


def pointwise(conv: nn.Conv1d, h: torch.Tensor) -> torch.Tensor:
    """A kernel-1 Conv1d as a matrix product: (out, in) @ (B, in, T) + bias -> (B, out, T)."""
    return torch.matmul(conv.weight.squeeze(-1), h) + conv.bias[:, None]


def pointwise_frames_last(conv: nn.Conv1d, h: torch.Tensor) -> torch.Tensor:
    """The same layer on (B, T, in) -> (B, T, out): one matrix product over all B * T frames."""
    return F.linear(h, conv.weight[:, :, 0], conv.bias)


class Block(nn.Module):
    """One ConvNeXt block over time, (B, W, T) + embedding (B, E) -> (B, W, T)."""

    def __init__(self, width: int, kernel: int, expansion: int, emb_dim: int, activation: str = "silu",
                 drop_path: float = 0.0):
        super().__init__()
        self.drop_path = drop_path
        self.generator = None  # torch.Generator for the drop-path draws (None: torch's global one)
        self.act = ACTIVATIONS[activation]()
        self.pad = (kernel - 1) // 2
        self.dwconv = nn.Conv1d(width, width, kernel, groups=width)
        self.temb = nn.Linear(emb_dim, width)
        self.norm = ChannelNorm(width)
        self.pw1 = nn.Conv1d(width, expansion * width, 1)
        self.pw2 = nn.Conv1d(expansion * width, width, 1)
        self.gamma = nn.Parameter(torch.full((width, 1), 0.1))

    def forward(self, h: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        y = F.pad(h, (self.pad, self.pad), mode="replicate") if self.pad else h
        y = self.dwconv(y) + self.temb(emb)[:, :, None]
        if torch.onnx.is_in_onnx_export():
            y = pointwise(self.pw2, self.act(pointwise(self.pw1, self.norm(y))))
        else:  # eager torch (training): the same per-frame MLP on (B, T, W), see frames_last
            y = y.transpose(1, 2)
            y = pointwise_frames_last(self.pw2, self.act(pointwise_frames_last(self.pw1, self.norm.frames_last(y))))
            y = y.transpose(1, 2)
        if self.training and self.drop_path != 0:  # stochastic depth: skip the block for some crops
            if self.drop_path < 0:
                raise ValueError("drop_path -1 (auto) in training: use cfg.resolved(clip_frames, repetition) first")
            keep = (torch.rand(y.shape[0], 1, 1, generator=self.generator) >= self.drop_path).to(y)
            y = y * keep / (1.0 - self.drop_path)
        return h + self.gamma * y


class Denoiser(nn.Module):
    """x0 = net(x_t, t). channels: C, the feature count; the rest comes from cfg (depth, width,
    kernel, expansion, time_dim, skip). alphas_cumprod: (T,) the schedule's, needed when cfg.skip
    (default: trainer.learn.diffusion.Diffusion(cfg.schedule, cfg.timesteps))."""

    def __init__(self, channels: int, cfg: TrainConfig, alphas_cumprod=None):
        super().__init__()
        if cfg.kernel < 1:
            raise ValueError("cfg.kernel is 0 (auto): use cfg.resolved(clip_frames, repetition) first")
        self.channels = channels
        self.skip = cfg.skip
        if cfg.skip:
            if alphas_cumprod is None:
                from .diffusion import Diffusion

                alphas_cumprod = Diffusion(cfg.schedule, cfg.timesteps).alphas_cumprod
            ab = torch.as_tensor(alphas_cumprod, dtype=torch.float64)
            self.register_buffer("sqrt_ab", ab.sqrt().float(), persistent=False)
            self.register_buffer("sqrt_1mab", (1 - ab).sqrt().float(), persistent=False)
        self.time_dim = cfg.time_dim
        emb = 4 * cfg.time_dim
        self.time_mlp = nn.Sequential(nn.Linear(cfg.time_dim, emb), ACTIVATIONS[cfg.activation](), nn.Linear(emb, emb))
        self.stem = nn.Conv1d(channels, cfg.width, 1)
        nt = cfg.temporal_block_count()
        self.blocks = nn.ModuleList(Block(cfg.width, cfg.kernel if i < nt else 1, cfg.expansion, emb, cfg.activation,
                                          cfg.drop_path)
                                    for i in range(cfg.depth))
        self.head_norm = ChannelNorm(cfg.width)
        self.head = nn.Conv1d(cfg.width, channels, 1)

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        emb = self.time_mlp(timestep_embedding(t, self.time_dim))
        h = pointwise(self.stem, x)
        for block in self.blocks:
            h = block(h, emb)
        if torch.onnx.is_in_onnx_export():
            out = pointwise(self.head, self.head_norm(h))
        else:
            out = pointwise_frames_last(self.head, self.head_norm.frames_last(h.transpose(1, 2))).transpose(1, 2)
        if not self.skip:
            return out
        i = t.long().clamp(0, self.sqrt_ab.shape[0] - 1)
        return self.sqrt_ab[i].view(-1, 1, 1) * x + self.sqrt_1mab[i].view(-1, 1, 1) * out


def count_parameters(net: nn.Module) -> int:
    return int(sum(p.numel() for p in net.parameters()))

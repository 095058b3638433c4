"""trainer/learn/model.py: shapes for any length, the receptive field, the timestep input."""
import dataclasses

import pytest
import torch

from trainer.learn.config import TrainConfig
from trainer.learn.model import Denoiser, count_parameters, drop_path_for, min_frames, receptive_field, timestep_embedding
from trainer.motion.repetition import RF_MIN, RF_SCALE, rf_fraction_for

SMALL = TrainConfig(depth=3, width=16, kernel=5, time_dim=16)


@pytest.mark.parametrize("T", [1, 2, 17, 64, 301])
def test_output_has_the_input_shape_for_any_length(T):
    torch.manual_seed(0)
    net = Denoiser(11, SMALL).eval()
    x = torch.randn(3, 11, T)
    y = net(x, torch.tensor([0.0, 10.0, 999.0]))
    assert y.shape == x.shape and torch.isfinite(y).all()


@pytest.mark.parametrize("depth,kernel,nt", [(3, 5, 0), (6, 7, 0), (2, 3, 0), (4, 1, 0), (6, 3, 2), (4, 5, 1)])
def test_receptive_field_is_the_span_of_the_gradient_of_one_output_frame(depth, kernel, nt):
    cfg = dataclasses.replace(SMALL, depth=depth, kernel=kernel, temporal_blocks=nt)
    torch.manual_seed(1)
    net = Denoiser(5, cfg).double().eval()
    L, mid = 101, 50
    x = torch.randn(1, 5, L, dtype=torch.float64, requires_grad=True)
    net(x, torch.tensor([300.0], dtype=torch.float64))[0, :, mid].sum().backward()
    nz = torch.nonzero(x.grad.abs().sum(dim=1)[0] > 0).flatten()
    span = int(nz.max() - nz.min() + 1)
    assert span == receptive_field(cfg) == (nt or depth) * (kernel - 1) + 1
    assert int(nz.min()) == mid - (span - 1) // 2  # centred


def test_output_depends_on_the_timestep_and_the_parameters_count():
    torch.manual_seed(0)
    net = Denoiser(7, SMALL).eval()
    x = torch.randn(2, 7, 20)
    a, b = net(x, torch.tensor([5.0, 5.0])), net(x, torch.tensor([5.0, 900.0]))
    assert torch.allclose(a[0], b[0]) and not torch.allclose(a[1], b[1], atol=1e-4)
    assert count_parameters(net) == sum(p.numel() for p in net.parameters()) > 0
    wide = Denoiser(7, dataclasses.replace(SMALL, width=32))
    assert count_parameters(wide) > count_parameters(net)


def test_auto_kernel_follows_the_clip_length():
    cfg = TrainConfig(rf_fraction=0.22)
    assert cfg.resolved(384).kernel == 15 and receptive_field(cfg.resolved(384)) == 85  # 0.22 * 384 = 84.5
    assert cfg.resolved(90).kernel == 5 and cfg.resolved(3).kernel == 3
    assert dataclasses.replace(cfg, kernel=7).resolved(384).kernel == 7
    for F in (10, 50, 200, 1000):
        rf = receptive_field(cfg.resolved(F))
        assert abs(rf - 0.22 * F) <= cfg.depth or cfg.resolved(F).kernel == 3
    few = dataclasses.replace(cfg, temporal_blocks=3).resolved(384)  # the same field from 3 temporal blocks
    assert few.kernel == 29 and receptive_field(few) == 85
    half = dataclasses.replace(cfg, rf_scale=0.5).resolved(384)
    assert abs(receptive_field(half) - 0.11 * 384) <= cfg.depth
    with pytest.raises(ValueError, match="auto"):
        Denoiser(5, cfg)


def test_default_receptive_field_follows_the_clips_repetition():
    cfg = TrainConfig()  # rf_fraction 0: from the clip's repetition
    with pytest.raises(ValueError, match="repetition"):
        cfg.resolved(384)
    rf = [receptive_field(cfg.resolved(384, r)) for r in (0.0, 0.4, 0.8, 1.0)]
    assert rf == sorted(rf, reverse=True) and rf[0] > 3 * rf[-1]  # the more it repeats, the shorter the view
    assert cfg.resolved(384, 0.4).rf_fraction == pytest.approx(rf_fraction_for(0.4)) == pytest.approx(0.21)
    assert rf_fraction_for(0.0) == RF_SCALE and rf_fraction_for(1.0) == RF_MIN


def test_min_frames_and_timestep_embedding():
    cfg = TrainConfig(kernel=7)
    assert min_frames(cfg) == receptive_field(cfg) // 2 + 1 == 19
    assert min_frames(dataclasses.replace(SMALL, kernel=1)) == 2
    e = timestep_embedding(torch.tensor([0.0, 1.0]), 8)
    assert e.shape == (2, 8)
    assert torch.allclose(e[0], torch.tensor([1.0] * 4 + [0.0] * 4))
    assert torch.allclose(e[1, 0], torch.cos(torch.tensor(1.0)))


def test_drop_path_drops_whole_blocks_per_crop_in_training_only():
    cfg = dataclasses.replace(SMALL, drop_path=0.5)
    torch.manual_seed(0)
    net = Denoiser(7, cfg).double()
    x, t = torch.randn(64, 7, 20, dtype=torch.float64), torch.full((64,), 100.0, dtype=torch.float64)
    plain = Denoiser(7, SMALL).double().eval()
    plain.load_state_dict(net.state_dict())
    assert torch.equal(net.eval()(x, t), plain(x, t))  # sampling uses every block
    torch.manual_seed(1)
    y = net.train()(x, t)
    torch.manual_seed(1)  # the same draws: one keep/drop per crop and block, survivors scaled by 1 / (1 - p)
    emb = plain.time_mlp(timestep_embedding(t, SMALL.time_dim))
    h = plain.stem.weight.squeeze(-1) @ x + plain.stem.bias[:, None]
    kept = []
    for block in plain.blocks:
        keep = (torch.rand(64, 1, 1) >= 0.5).double()
        kept.append(keep.flatten())
        h = h + (block(h, emb) - h) * keep / 0.5
    ref = plain.head.weight.squeeze(-1) @ plain.head_norm(h) + plain.head.bias[:, None]
    assert torch.allclose(y, ref, atol=1e-10)
    kept = torch.stack(kept)
    assert 0 < kept.mean() < 1 and (kept.sum(dim=0) == 0).any()  # some crops lost every block
    with pytest.raises(Exception, match="drop_path"):
        dataclasses.replace(SMALL, drop_path=1.0).validate()


def test_automatic_drop_path_follows_the_clip_length_in_receptive_fields():
    # the four evaluation clips (frames at 30 fps, default receptive field): crab, walk, chicken, kick
    assert [drop_path_for(f, rf) for f, rf in ((384, 85), (91, 13), (201, 13), (358, 13))] == [0.0, 0.0, 0.25, 0.62]
    assert drop_path_for(37 * 13, 13) == 0.7 == drop_path_for(10_000, 13)  # capped
    auto = TrainConfig(rf_fraction=0.04)  # drop_path -1 by default
    assert auto.drop_path == -1
    r = auto.resolved(358)
    assert r.drop_path == drop_path_for(358, receptive_field(r)) == 0.62
    assert dataclasses.replace(auto, drop_path=0.1).resolved(358).drop_path == 0.1  # set by hand: kept
    fixed = dataclasses.replace(auto, kernel=3)  # a kernel given by hand still gets the automatic drop path
    assert fixed.resolved(358).drop_path == 0.62 and fixed.resolved(358).kernel == 3
    assert TrainConfig.from_json({"kernel": 5}).drop_path == 0.0  # configs saved before the field: none
    TrainConfig(drop_path=-1).validate()
    with pytest.raises(Exception, match="drop_path"):
        TrainConfig(drop_path=-0.5).validate()
    net = Denoiser(7, dataclasses.replace(SMALL, drop_path=-1))
    net.eval()(torch.randn(1, 7, 9), torch.tensor([3.0]))  # sampling never needs it
    with pytest.raises(ValueError, match="resolved"):
        net.train()(torch.randn(1, 7, 9), torch.tensor([3.0]))


def test_eager_ops_compute_what_the_exported_graph_computes(monkeypatch):
    """Training runs the per-frame MLP and norms with fused ops on (B, T, W); the ONNX export
    traces the written-out ones. Same outputs and same gradients (float64, so up to rounding)."""
    torch.manual_seed(3)
    net = Denoiser(9, dataclasses.replace(SMALL, drop_path=0.0)).double().train()
    x = torch.randn(4, 9, 23, dtype=torch.float64)
    t = torch.tensor([0.0, 5.0, 400.0, 999.0], dtype=torch.float64)

    def output_and_grads():
        net.zero_grad()
        y = net(x, t)
        (y * torch.linspace(-1, 1, y.numel(), dtype=torch.float64).view_as(y)).sum().backward()
        return y.detach().clone(), [p.grad.clone() for p in net.parameters()]

    fused, fused_grads = output_and_grads()
    monkeypatch.setattr(torch.onnx, "is_in_onnx_export", lambda: True)
    written, written_grads = output_and_grads()
    assert torch.allclose(fused, written, rtol=0, atol=1e-12)
    assert fused.abs().max() > 0.1  # a real output, not zeros
    for a, b in zip(fused_grads, written_grads):
        assert torch.allclose(a, b, rtol=1e-9, atol=1e-12)

"""trainer/learn/train.py and the train command (trainer/cli/cmd_train.py) with tiny configs on a short clip: outputs, determinism, resume, refusals."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from trainer.__main__ import main
from trainer.motion.bvh import read_bvh, save_bvh
from trainer.learn.config import TrainConfig
from trainer.learn.diffusion import Diffusion
from trainer.motion.features import decode
from trainer.motion.fk import fk
from trainer.learn.manifest import validate_manifest
from trainer.motion.rotations import sixd_to_matrix
from trainer.learn.clip import load_clip, normalization
from trainer.learn.train import Losses, Trainer
from trainer.contract.vectors import small_motion

TINY = ["--width", "16", "--depth", "2", "--kernel", "3", "--time-dim", "16", "--batch", "8", "--quiet"]
CFG = TrainConfig(width=16, depth=2, kernel=3, time_dim=16, batch=8, max_steps=20, warmup_steps=5)
CHICKEN_TPOSE = Path("../shared/bvh/Anytop/Chicken_TPOSE.bvh")


@pytest.fixture(scope="module")
def clip_path(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("clip") / "walker.bvh"
    save_bvh(small_motion(60), p)
    return p


def test_train_command_writes_a_valid_model_folder(clip_path, tmp_path, capsys):
    out = tmp_path / "walker"
    assert main(["train", str(clip_path), "--out", str(out), "--max-steps", "12", *TINY]) == 0
    m = json.loads((out / "manifest.json").read_text())
    validate_manifest(m)
    C, F = m["features"]["num_channels"], m["training"]["clip_frames"]
    assert F == 60 and m["training"]["steps"] == 12 and m["training"]["config"]["width"] == 16
    assert m["model"]["receptive_field"] == 5 and m["model"]["min_frames"] == 3
    # 60 frames = 12 receptive fields: the automatic drop path 0.03 * (12 - 7), recorded as a number
    assert m["training"]["config"]["drop_path"] == 0.15
    assert "drop path 0.15 (automatic: the clip is 12.0 receptive fields long)" in capsys.readouterr().out
    z = np.fromfile(out / "clip.f32", dtype="<f4").reshape(C, F)
    mean, std = np.array(m["normalization"]["mean"]), np.array(m["normalization"]["std"])
    clip = read_bvh(str(out / "clip.bvh"))
    assert clip.skeleton.names == small_motion(2).skeleton.names and clip.num_frames == F
    # the features are the clip's own, normalised: decoding them reproduces clip.bvh's pose
    from trainer.motion.features import FeatureSpec
    from trainer.motion.motion import local_transforms
    x = z.astype(np.float64) * std[:, None] + mean[:, None]
    trans, rots = decode(x, FeatureSpec.from_json(m["features"]), clip.skeleton, m["start"])
    t2, r2 = local_transforms(clip)
    np.testing.assert_allclose(rots, r2, atol=1e-5)
    np.testing.assert_allclose(trans, t2, atol=1e-3)
    assert (out / "checkpoint.pt").is_file() and (out / "model.onnx").stat().st_size > 1000


def test_same_seed_same_weights_other_seed_other_weights(clip_path):
    def weights(seed):
        cfg = dataclasses.replace(CFG, seed=seed)
        tr = Trainer(cfg, load_clip(str(clip_path), cfg, 3))
        tr.fit(progress=False)
        return torch.cat([p.flatten() for p in tr.ema.parameters()])

    a, b, c = weights(0), weights(0), weights(1)
    assert torch.equal(a, b)
    assert not torch.allclose(a, c)


def test_training_lowers_the_loss_on_a_fixed_batch(clip_path):
    cfg = dataclasses.replace(CFG, max_steps=80, lr=3e-3)
    tr = Trainer(cfg, load_clip(str(clip_path), cfg, 3))
    g = torch.Generator().manual_seed(123)
    x0 = tr.data[:, :tr.L][None].repeat(16, 1, 1)
    t = torch.randint(0, 1000, (16,), generator=g)
    noise = torch.randn(x0.shape, generator=g)
    x_t = tr.diffusion.q_sample(x0, t, noise)

    def loss(net):
        with torch.no_grad():
            return float(((net(x_t, t.float()) - x0) ** 2).mean())

    before = loss(tr.net)
    tr.fit(progress=False)
    assert loss(tr.net) < 0.7 * before


def test_checkpoint_resume_continues_exactly(clip_path, tmp_path):
    cfg = dataclasses.replace(CFG, max_steps=10, drop_path=0.5)  # drop path's draws are checkpointed too
    clip = load_clip(str(clip_path), cfg, 3)
    straight = Trainer(cfg, clip)
    for _ in range(10):
        straight.step(straight.progress())
    first = Trainer(cfg, clip)
    for _ in range(4):
        first.step(first.progress())
    first.save_checkpoint(tmp_path / "checkpoint.pt")
    resumed = Trainer(dataclasses.replace(cfg, seed=99), clip)
    resumed.load_state_dict(torch.load(tmp_path / "checkpoint.pt", weights_only=False))
    for _ in range(6):
        resumed.step(resumed.progress())
    assert resumed.step_count == 10
    for a, b in zip(straight.ema.parameters(), resumed.ema.parameters()):
        assert torch.equal(a, b)


def test_resume_command_and_ctrl_c_export(clip_path, tmp_path, monkeypatch):
    out = tmp_path / "m"
    assert main(["train", str(clip_path), "--out", str(out), "--max-steps", "6", *TINY]) == 0
    assert main(["train", str(clip_path), "--out", str(out), "--resume", "--max-steps", "9", "--quiet"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["training"]["steps"] == 9 and m["training"]["config"]["width"] == 16

    real_step = Trainer.step

    def step(self, progress):
        if self.step_count == 3:
            raise KeyboardInterrupt
        return real_step(self, progress)

    monkeypatch.setattr(Trainer, "step", step)
    out2 = tmp_path / "m2"
    assert main(["train", str(clip_path), "--out", str(out2), "--max-steps", "50", *TINY]) == 130
    m2 = json.loads((out2 / "manifest.json").read_text())
    assert m2["training"]["steps"] == 3 and (out2 / "checkpoint.pt").is_file() and (out2 / "model.onnx").is_file()


def _refused(args, capsys) -> str:
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_refuses_a_clip_too_short_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "tpose"
    err = _refused(["train", str(CHICKEN_TPOSE), "--out", str(out), "--max-steps", "2", "--quiet"], capsys)
    assert "3 frames" in err and "needs at least" in err
    assert not out.exists()


def test_refuses_a_motionless_and_a_malformed_file(tmp_path, capsys):
    m = small_motion(40)
    m.data[:] = m.data[0]
    still = tmp_path / "still.bvh"
    save_bvh(m, still)
    err = _refused(["train", str(still), "--out", str(tmp_path / "a"), "--quiet"], capsys)
    assert "no motion" in err and not (tmp_path / "a").exists()
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n")
    err = _refused(["train", str(bad), "--out", str(tmp_path / "b"), "--quiet"], capsys)
    assert "bad.bvh:4" in err and not (tmp_path / "b").exists()
    err = _refused(["train", str(tmp_path / "missing.bvh"), "--out", str(tmp_path / "c")], capsys)
    assert "no such file" in err


def test_normalization_floors_small_stds_and_leaves_constants_alone(clip_path):
    clip = load_clip(str(clip_path), CFG, 3)
    x = clip.x.copy()
    rot = clip.spec.of_kind("rotation")[0]
    x[rot.offset] = 0.5  # constant channel
    x[rot.offset + 1] = 0.2 + 1e-6 * np.arange(x.shape[1])  # nearly constant
    mean, std = normalization(x, clip.spec, 0.01)
    assert std[rot.offset] == 1.0 and mean[rot.offset] == 0.5
    rows = np.concatenate([np.arange(s.offset, s.offset + s.size) for s in clip.spec.of_kind("rotation")])
    assert std[rot.offset + 1] == pytest.approx(0.01 * x[rows].std(axis=1).max())
    assert np.all(std > 0)


def test_fk_loss_positions_match_numpy_fk(clip_path):
    cfg = dataclasses.replace(CFG, fk_loss=1.0, velocity_loss=1.0)
    clip = load_clip(str(clip_path), cfg, 3)
    losses = Losses(cfg, clip, "cpu")
    z = torch.tensor(clip.z[None])
    pos = losses.positions(z)[0].numpy()
    trans, rots = decode(clip.x, clip.spec, clip.motion.skeleton)
    rr = clip.spec.slice("root_rotation")
    trans[:, 0] = 0.0
    rots[:, 0] = sixd_to_matrix(clip.x[rr.offset:rr.offset + 6].T)
    want, _ = fk(clip.motion.skeleton.parents, trans, rots)
    np.testing.assert_allclose(pos, want / clip.motion.skeleton.rest_size(), atol=1e-4)
    loss, parts = losses(z + 0.1, z)
    assert set(parts) == {"x0", "velocity", "fk"} and parts["fk"] > 0 and parts["velocity"] < 1e-10


def test_contact_loss_penalises_sliding_contacts(clip_path):
    cfg = dataclasses.replace(CFG, contacts=True, contact_loss=1.0)
    clip = load_clip(str(clip_path), cfg, 3)
    losses = Losses(cfg, clip, "cpu")
    z = torch.tensor(clip.z[None])
    c = clip.spec.of_kind("contact")
    assert c
    on = z.clone()
    on[:, c[0].offset] = (1.0 - torch.tensor(clip.mean[c[0].offset])) / float(clip.std[c[0].offset])
    moving = losses.contact(z, losses.positions(z), on)
    assert moving > 0
    off = z.clone()
    off[:, [s.offset for s in c]] = (0.0 - torch.tensor(clip.mean[[s.offset for s in c]])[None, :, None]).float() / \
        torch.tensor(clip.std[[s.offset for s in c]])[None, :, None].float()
    assert losses.contact(z, losses.positions(z), off) == 0


def test_train_ends_saying_what_to_open_next_and_logs_plain_progress(clip_path, tmp_path, capsys):
    out = tmp_path / "walker"
    shown = [a for a in TINY if a != "--quiet"]  # with progress: stderr is a pipe here, not a terminal
    assert main(["train", str(clip_path), "--out", str(out), "--max-steps", "40", *shown]) == 0
    cap = capsys.readouterr()
    lines = cap.out.splitlines()
    nxt = "\n".join(lines[lines.index("next:"):])
    assert "npm start" in nxt and "http://127.0.0.1:5173" in nxt
    assert f"drop the files of {out} onto the page" in nxt
    assert f"npm run trainer -- sample {out} --n 5 --out samples/walker" in nxt
    assert lines[-1] == "budget: too few steps to tell whether the model had finished learning"  # 40 steps
    assert "\r" not in cap.err
    progress = [line for line in cap.err.splitlines() if line.startswith("train ")]
    assert 1 <= len(progress) <= 21 and progress[-1].startswith("train 100% 40/40 steps")


def test_next_steps_of_a_model_the_site_lists(tmp_path, monkeypatch):
    from trainer.learn import manifest as mf
    from trainer.cli.cmd_train import next_steps

    monkeypatch.setattr(mf, "MODELS_DIR", tmp_path / "models")
    text = next_steps(tmp_path / "models" / "walker", {"name": "walker"})
    assert "npm start" in text and "pick the model 'walker'" in text and "drop" not in text
    assert f"npm run trainer -- sample {tmp_path / 'models' / 'walker'} --n 5" in text


def test_root_loss_weight_weights_the_root_channels_of_both_terms(clip_path):
    clip = load_clip(str(clip_path), CFG, 3)
    z = torch.tensor(clip.z[None])
    err = torch.zeros_like(z)
    root = [c for s in clip.spec.slices if s.kind in ("root_height", "root_velocity", "yaw_rate")
            for c in range(s.offset, s.offset + s.size)]
    assert root and len(root) < z.shape[1]
    err[:, root] = 0.1  # an error on the root's channels only, the same on every frame
    plain, _ = Losses(CFG, clip, "cpu")(z + err, z)
    w = 10.0
    cfg = dataclasses.replace(CFG, root_loss_weight=w)
    loss, parts = Losses(cfg, clip, "cpu")(z + err, z)
    C = z.shape[1]
    mean_w = (w * len(root) + (C - len(root))) / C  # the weights are divided by their mean
    assert float(parts["x0"]) == pytest.approx(float(plain) * w / mean_w, rel=1e-5)
    assert float(parts["velocity"]) < 1e-12  # a constant error has no frame-to-frame part
    other = torch.zeros_like(z)
    other[:, [c for c in range(C) if c not in root][0]] = 0.1  # one joint channel instead
    a, _ = Losses(CFG, clip, "cpu")(z + other, z)
    b, _ = Losses(cfg, clip, "cpu")(z + other, z)
    assert float(b) == pytest.approx(float(a) / mean_w, rel=1e-5)
    assert Losses(CFG, clip, "cpu").channel_weight is None

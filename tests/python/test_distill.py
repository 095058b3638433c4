"""trainer/learn/distill.py, distill_model.py and onnx_weights.py: the few-step student."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from trainer.__main__ import main
from trainer.errors import UserError
from trainer.learn import distill, distill_model
from trainer.learn.config import TrainConfig
from trainer.learn.diffusion import Diffusion, respaced_timesteps
from trainer.learn.export import export_onnx
from trainer.learn.manifest import load_model_dir, manifest_problems
from trainer.learn.model import Denoiser
from trainer.learn.onnx_weights import check_against_onnx, denoiser_from_onnx



@pytest.fixture(scope="module")
def model_dir(walker_model) -> Path:
    return walker_model


def test_grid_targets_step_to_the_entry_below():
    grid = distill.visits(1000, 8)
    assert grid.tolist() == respaced_timesteps(1000, 8)  # [0, 143, 285, ..., 999]
    t = np.array([999, 143, 0, 950, 200, 1])
    assert distill.grid_targets(grid, t).tolist() == [856, 0, -1, 856, 143, 0]
    start = distill.visits(1000, 8, 950)  # an SDEdit start visits t0, then the entries below it
    assert start.tolist() == [0, 143, 285, 428, 571, 714, 856, 950]
    assert distill.grid_targets(start, np.array([950, 999])).tolist() == [856, 950]
    rng = np.random.default_rng(0)
    drawn = distill.draw_steps(grid, 1000, 4000, rng)
    on_grid = np.isin(drawn, grid).mean()
    assert 0.7 < on_grid < 0.8 and drawn.min() >= 0 and drawn.max() <= 999  # OFF_GRID = 0.25 anywhere


def test_automatic_steps_halve_the_calibrated_calls():
    assert [distill.auto_steps(c) for c in (4, 6, 8, 15, 30, 50)] == [4, 4, 4, 8, 15, 25]
    assert [distill.auto_substeps(k) for k in (4, 8, 15)] == [12, 6, 3]


def test_a_teacher_that_knows_x0_gives_its_x0_as_the_target():
    """DDIM with the exact x0 of a point mass lands on the same line in one step as in many, so
    the student's target is that x0 at every step, on the grid, between entries and at t = 0."""
    diff = Diffusion("cosine", 1000)
    x0 = torch.randn(6, 3, 5)
    teacher = lambda x, t: x0.clone()  # noqa: E731
    t = np.array([999, 856, 300, 143, 17, 0])
    s = distill.grid_targets(distill.visits(1000, 8), t)
    x_t = diff.q_sample(x0, t, torch.randn(6, 3, 5)).float()
    got = distill.teacher_targets(diff, teacher, x_t, t, s, substeps=6)
    assert torch.allclose(got, x0, atol=1e-4)


def test_the_target_makes_one_ddim_step_land_where_the_teacher_did():
    """With a teacher whose x0 depends on x_t, one DDIM step t -> s with the target x0 gives the
    teacher's x_s after its substeps (the definition of the target)."""
    diff = Diffusion("cosine", 1000)
    teacher = lambda x, t: 0.5 * x + 0.01 * t.view(-1, 1, 1)  # noqa: E731
    t, s = np.array([999, 500]), np.array([856, 285])
    x_t = torch.randn(2, 3, 4)
    target = distill.teacher_targets(diff, teacher, x_t, t, s, substeps=4).double()
    ab = diff.alphas_cumprod
    x = x_t.double()
    for j in range(4):  # the teacher's own DDIM substeps, written out
        u = np.round(t - j * (t - s) / 4).astype(int)
        un = np.round(t - (j + 1) * (t - s) / 4).astype(int)
        p = teacher(x.float(), torch.as_tensor(u, dtype=torch.float32)).double()
        a, an = torch.as_tensor(ab[u]).view(-1, 1, 1), torch.as_tensor(ab[un]).view(-1, 1, 1)
        x = an.sqrt() * p + (1 - an).sqrt() * (x - a.sqrt() * p) / (1 - a).sqrt()
    a_t, a_s = torch.as_tensor(ab[t]).view(-1, 1, 1), torch.as_tensor(ab[s]).view(-1, 1, 1)
    one = a_s.sqrt() * target + (1 - a_s).sqrt() * (x_t.double() - a_t.sqrt() * target) / (1 - a_t).sqrt()
    assert torch.allclose(one, x, atol=1e-4)


def test_weights_read_back_from_onnx_give_the_same_network(model_dir, tmp_path):
    manifest, onnx_path = load_model_dir(model_dir)
    net, cfg = denoiser_from_onnx(manifest, onnx_path)
    assert cfg.width == 16 and cfg.depth == 2
    assert check_against_onnx(net, onnx_path, manifest["features"]["num_channels"]) < 1e-5
    other = TrainConfig(width=16, depth=3, kernel=3, time_dim=16).to_json()  # a config the graph was not made with
    with pytest.raises(UserError, match="MatMul/Add weights for a depth-3 network"):
        denoiser_from_onnx(dict(manifest, training=dict(manifest["training"], config=other)), onnx_path)
    C = manifest["features"]["num_channels"]
    torch.manual_seed(1)
    stranger, _ = export_onnx(Denoiser(C, TrainConfig.from_json(manifest["training"]["config"])), C,
                              TrainConfig.from_json(manifest["training"]["config"]))
    (tmp_path / "m.onnx").write_bytes(stranger)
    with pytest.raises(UserError, match="away from onnxruntime"):
        check_against_onnx(net, tmp_path / "m.onnx", C)


def test_distilling_lowers_the_loss_and_leaves_the_teacher_alone(model_dir):
    manifest, onnx_path = load_model_dir(model_dir)
    teacher, _ = denoiser_from_onnx(manifest, onnx_path)
    before = [p.detach().clone() for p in teacher.parameters()]
    z = np.fromfile(model_dir / "clip.f32", dtype=np.float32).reshape(manifest["features"]["num_channels"], -1)
    d = distill.Distiller(teacher, Diffusion.from_json(manifest["diffusion"]), z, 24, steps=4, substeps=3, lr=1e-3)
    d.fit(max_steps=60, progress=False)
    assert d.step_count == 60 and np.isfinite(d.losses).all()
    assert np.mean(d.losses[-10:]) < np.mean(d.losses[:10])
    assert all(torch.equal(a, b) for a, b in zip(before, teacher.parameters()))


def _distill(model_dir, monkeypatch, ok: bool, tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    for f in model_dir.iterdir():
        (folder / f.name).write_bytes(f.read_bytes())
    m = json.loads((folder / "manifest.json").read_text())
    m["sampling"].update(sampler="ddim", steps=50)  # what the student's 4 steps are compared with
    (folder / "manifest.json").write_text(json.dumps(m))

    def check(manifest, teacher, student, clip, clip_z, steps, n=8, seeds=distill_model.SEEDS):
        assert manifest["model"]["student"] == {"file": "student.onnx", "steps": steps, "substeps": 2}
        return {"ok": ok, "steps": steps, "seeds": list(seeds), "samples": n, "variety": 1.0, "tolerance": {},
                "reference_scores": [], "student_scores": [], "misses": [] if ok else ["seed 101: coverage 0.5 against 0.9"]}

    monkeypatch.setattr(distill_model, "check_student", check)
    return folder, distill_model.distill_model_dir(folder, steps=4, minutes=0.02, substeps=2, progress=False)


def test_a_student_that_passes_becomes_the_default_sampler(model_dir, monkeypatch, tmp_path, capsys):
    folder, (manifest, record, adopted) = _distill(model_dir, monkeypatch, True, tmp_path)
    assert adopted and (folder / "student.onnx").is_file()
    saved = json.loads((folder / "manifest.json").read_text())
    assert saved["sampling"]["sampler"] == "distilled" and saved["sampling"]["steps"] == 4
    assert saved["model"]["student"]["steps"] == 4 and saved["training"]["distillation"]["distill_steps"] > 0
    before = saved["training"]["distillation"]["sampler_before"]  # what the folder sampled with until now
    assert saved["sampling"]["solver"] == {"sampler": before[0], "steps": before[1]}
    assert not manifest_problems(saved)
    assert main(["sample", str(folder), "--n", "1", "--seconds", "1", "--no-foot-lock", "--out", str(tmp_path / "a")]) == 0
    assert "distilled, 4 steps)" in capsys.readouterr().out
    assert main(["sample", str(folder), "--n", "1", "--seconds", "1", "--sampler", "distilled", "--steps", "5",
                 "--out", str(tmp_path / "b")]) == 1
    assert "distilled for 4 steps" in capsys.readouterr().err
    assert main(["sample", str(folder), "--n", "1", "--seconds", "1", "--steps", "5", "--no-foot-lock",
                 "--out", str(tmp_path / "b")]) == 0  # another count without --sampler: the solver's, on the model
    assert "dpmpp2m, 5 steps)" in capsys.readouterr().out
    (folder / "student.onnx").unlink()
    assert main(["sample", str(folder), "--n", "1", "--seconds", "1", "--out", str(tmp_path / "c")]) == 1
    assert "student.onnx" in capsys.readouterr().err and not (tmp_path / "c").exists()


def test_a_student_that_misses_is_not_kept(model_dir, monkeypatch, tmp_path, capsys):
    folder, (manifest, record, adopted) = _distill(model_dir, monkeypatch, False, tmp_path)
    before = json.loads((model_dir / "manifest.json").read_text())
    before["sampling"].update(sampler="ddim", steps=50)
    assert not adopted and not (folder / "student.onnx").exists()
    saved = json.loads((folder / "manifest.json").read_text())
    assert saved["sampling"] == before["sampling"] and "student" not in saved["model"]
    assert "not kept: outside the tolerance" in distill_model.describe(record, adopted)
    assert main(["sample", str(folder), "--n", "1", "--sampler", "distilled", "--out", str(tmp_path / "a")]) == 1
    assert "no student network" in capsys.readouterr().err


def test_manifest_rules_for_the_student(model_dir):
    manifest, _ = load_model_dir(model_dir)
    student = {"file": "student.onnx", "steps": 8}
    m = dict(manifest, model=dict(manifest["model"], student=student), sampling=dict(manifest["sampling"], sampler="distilled", steps=8))
    assert not manifest_problems(m)
    assert any("sampling/steps: is 6, model/student/steps is 8" in p
               for p in manifest_problems(dict(m, sampling=dict(m["sampling"], steps=6))))
    assert any("names no student network" in p
               for p in manifest_problems(dict(m, model=manifest["model"])))
    assert any("the same file as model/file" in p
               for p in manifest_problems(dict(m, model=dict(m["model"], student=dict(student, file=manifest["model"]["file"])))))
    solver = {"sampler": "dpmpp2m", "steps": 15}  # what a distilled folder runs on its own network
    assert not manifest_problems(dict(m, sampling=dict(m["sampling"], solver=solver)))
    assert any("sampling/solver: is given with sampling/sampler 'dpmpp2m'" in p
               for p in manifest_problems(dict(manifest, sampling=dict(manifest["sampling"], sampler="dpmpp2m", solver=solver))))
    assert any(p.startswith("sampling/solver") for p in manifest_problems(dict(m, sampling=dict(m["sampling"], solver={"sampler": "distilled", "steps": 6}))))


def test_distill_command_refuses_bad_requests(model_dir, capsys):
    assert main(["distill", str(model_dir), "--steps", "1"]) == 1
    assert "--steps is 1" in capsys.readouterr().err
    assert main(["distill", str(model_dir), "--minutes", "0"]) == 1
    assert "--minutes is 0" in capsys.readouterr().err


def test_calibrate_checks_the_student_again(model_dir, monkeypatch, tmp_path, capsys):
    """`trainer calibrate` sets the step count again and then checks the folder's student against
    the new settings: it stays the default while it passes, the solver's count comes back when not."""
    from trainer.learn import calibrate_steps
    from trainer.learn.calibrate import recalibrate

    none_passed = {"sampler": "dpmpp2m", "reference": ["ddim", 50], "samples": 8, "seeds": [101, 102],
                   "candidates": [4, 6], "tolerance": calibrate_steps.TOLERANCE, "steps_calls_scores_ok": []}
    monkeypatch.setattr(calibrate_steps, "calibrate_steps", lambda *a, **k: ("ddim", 50, dict(none_passed)))
    folder, (manifest, record, adopted) = _distill(model_dir, monkeypatch, True, tmp_path)
    assert adopted
    m = recalibrate(folder)
    assert m["sampling"]["sampler"] == "distilled" and m["sampling"]["steps"] == 4
    assert "it is the default sampler now" in capsys.readouterr().out

    def fail(manifest, teacher, student, clip, clip_z, steps, n=8, seeds=distill_model.SEEDS):
        return {"ok": False, "steps": steps, "seeds": list(seeds), "samples": n, "variety": 1.0, "tolerance": {},
                "reference_scores": [], "student_scores": [], "misses": ["seed 102: global_diversity 0.02 against 0.01"]}

    monkeypatch.setattr(distill_model, "check_student", fail)
    m = recalibrate(folder)
    assert (m["sampling"]["sampler"], m["sampling"]["steps"]) == ("ddim", 50)  # what the step calibration chose
    assert m["training"]["distillation"]["distill_steps"] > 0  # the distillation's own record is kept
    assert "not kept" in capsys.readouterr().out

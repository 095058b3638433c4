"""The train command's model folder survives kills, signals, a second training and a foreign
checkpoint: the kill cases run the real command in a subprocess and send it a real signal."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from trainer.__main__ import main
from trainer.io_utils import FolderLock
from trainer.motion.bvh import save_bvh
from trainer.contract.vectors import small_motion

REPO = Path(__file__).resolve().parents[2]
TINY = ["--width", "16", "--depth", "2", "--kernel", "3", "--time-dim", "16", "--batch", "8", "--quiet"]


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("clips")
    a, b = d / "walker.bvh", d / "longer.bvh"
    save_bvh(small_motion(60), a)
    save_bvh(small_motion(80), b)
    return a, b


def _refused(args, capsys) -> str:
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    return err


def _consistent(out: Path) -> dict:
    """The folder holds one run's whole model: its manifest, features and checkpoint agree."""
    m = json.loads((out / "manifest.json").read_text())
    C, F = m["features"]["num_channels"], m["training"]["clip_frames"]
    assert (out / "clip.f32").stat().st_size == 4 * C * F
    import onnx
    dims = onnx.load(str(out / "model.onnx")).graph.input[0].type.tensor_type.shape.dim
    assert dims[1].dim_value == C
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    assert state["run"] == m["training"]["run"] and state["step"] == m["training"]["steps"]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left
    return m


def _start(clip: Path, out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "trainer", "train", str(clip), "--out", str(out), "--minutes", "5",
                             *TINY, *extra], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(proc: subprocess.Popen, text: str) -> None:
    for line in proc.stdout:
        if text in line:
            return
    raise AssertionError(f"the training ended before printing {text!r}: {proc.stderr.read()}")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_checkpoint_and_export_like_ctrl_c(clips, tmp_path, sig):
    out = tmp_path / "m"
    proc = _start(clips[0], out)
    try:
        _wait_for(proc, "network")
        time.sleep(1.5)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert f"interrupted ({sig.name})" in stdout and "Traceback" not in stderr
    m = _consistent(out)
    assert m["training"]["steps"] > 0 and not (tmp_path / ".m.training").exists()
    assert not (tmp_path / ".m.lock").exists()


@pytest.mark.parametrize("delay", [0.0, 0.8])
def test_a_kill_during_export_leaves_the_old_model_or_the_new_one_whole(clips, tmp_path, delay):
    out = tmp_path / "m"
    assert main(["train", str(clips[1]), "--out", str(out), "--max-steps", "3", *TINY]) == 0
    (out / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = _start(clips[0], out)
    try:
        _wait_for(proc, "network")
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        _wait_for(proc, "interrupted")  # now it writes the checkpoint and exports
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        proc.kill()
    m = _consistent(out)
    assert (out / "notes.txt").read_text() == "mine"
    if m["training"]["clip_frames"] == 80:  # killed before the swap: the old model, byte for byte
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        staged = tmp_path / ".m.training" / "checkpoint.pt"  # the new run's checkpoint waits beside it
        assert not staged.exists() or torch.load(staged, weights_only=False)["clip_name"] == "walker.bvh"


def test_a_second_training_into_the_same_folder_is_refused_naming_the_first(clips, tmp_path, capsys):
    out = tmp_path / "m"
    lock = FolderLock(tmp_path / ".m.lock")
    assert lock.acquire() is None
    try:
        err = _refused(["train", str(clips[0]), "--out", str(out), "--max-steps", "2", *TINY], capsys)
    finally:
        lock.release()
    assert f"pid {os.getpid()}" in err and "another training" in err and not out.exists()


def test_an_unwritable_out_is_refused_before_training(clips, tmp_path, capsys):
    file = tmp_path / "a_file"
    file.write_text("x")
    for bad in (file, Path("/proc/herd-test/m")):
        t0 = time.monotonic()
        err = _refused(["train", str(clips[0]), "--out", str(bad), "--minutes", "5", *TINY], capsys)
        assert time.monotonic() - t0 < 20 and str(bad) in err
    assert file.read_text() == "x"


def test_retraining_keeps_the_folders_other_files_and_replaces_its_checkpoint(clips, tmp_path):
    out = tmp_path / "m"
    assert main(["train", str(clips[1]), "--out", str(out), "--max-steps", "3", *TINY]) == 0
    (out / "source.bvh").write_bytes(clips[1].read_bytes())
    assert main(["train", str(clips[0]), "--out", str(out), "--max-steps", "2", *TINY]) == 0
    m = _consistent(out)
    assert m["training"]["clip_frames"] == 60 and (out / "source.bvh").read_bytes() == clips[1].read_bytes()


def test_resume_refuses_another_clips_or_configs_checkpoint_in_one_line(clips, tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train", str(clips[0]), "--out", str(out), "--max-steps", "2", *TINY]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    err = _refused(["train", str(clips[1]), "--out", str(out), "--resume", "--max-steps", "4", "--quiet"], capsys)
    assert "another clip (walker.bvh" in err
    err = _refused(["train", str(clips[0]), "--out", str(out), "--resume", "--width", "32", "--quiet"], capsys)
    assert "--width 16, not 32" in err
    (out / "checkpoint.pt").write_bytes(b"garbage")
    err = _refused(["train", str(clips[0]), "--out", str(out), "--resume", "--quiet"], capsys)
    assert "not a readable checkpoint" in err
    before["checkpoint.pt"] = b"garbage"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_minutes_bounds_the_whole_run_and_calibration_yields_when_no_time_is_left(clips, tmp_path, capsys):
    t0 = time.monotonic()
    assert main(["train", str(clips[0]), "--out", str(tmp_path / "a"), "--minutes", "0.15", *TINY]) == 0
    took = time.monotonic() - t0
    out = capsys.readouterr().out
    assert "budget 0.15 min for the whole run: loading took" in out and took < 0.15 * 60 + 3
    assert main(["train", str(clips[0]), "--out", str(tmp_path / "b"), "--minutes", "0.0001", *TINY]) == 0
    out = capsys.readouterr().out
    assert "not calibrated: --minutes left 0 s" in out
    m = json.loads((tmp_path / "b" / "manifest.json").read_text())
    from trainer.learn.smoothing import DEFAULT_SMOOTHING
    assert m["sampling"]["smoothing"] == DEFAULT_SMOOTHING and "smoothing_calibration" not in m["training"]


def test_a_budget_too_short_to_calibrate_trains_instead(clips, tmp_path, capsys, monkeypatch):
    """A calibration that would take more than half of what --minutes leaves is left for later:
    the run trains for its whole budget rather than exporting an untrained model."""
    from trainer.learn.train import Trainer

    monkeypatch.setattr(Trainer, "calibration_seconds", lambda self: 60.0)  # more than half of 0.15 min
    assert main(["train", str(clips[0]), "--out", str(tmp_path / "a"), "--minutes", "0.15", *TINY]) == 0
    out = capsys.readouterr().out
    assert "calibrating the export would take about 60 s of them, so it is left for later" in out
    assert "not calibrated" in out and "python -m trainer calibrate" in out
    m = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert m["training"]["steps"] > 0 and m["training"]["seconds"] > 0.15 * 60 * 0.5
    assert "smoothing_calibration" not in m["training"]


def _star_bvh(joints: int, frames: int, frame_time: float = 1 / 30) -> str:
    """A root with joints - 1 children, every channel a sine: a skeleton of any size."""
    lines = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for j in range(1, joints):
        lines += [f"JOINT j{j}", "{", f"OFFSET {np.cos(j):.3f} 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation", "}"]
    t = np.arange(frames)[:, None] / 30
    data = 20 * np.sin(t * (1 + np.arange(3 * joints + 3) % 7))
    lines += ["}", "MOTION", f"Frames: {frames}", f"Frame Time: {frame_time!r}"]
    return "\n".join(lines + [" ".join(f"{v:.2f}" for v in row) for row in data]) + "\n"


@pytest.mark.parametrize("joints,frames,frame_time,expected", [
    (3, 40, 1000000.0, "Frame Time is 1e+06 s; at most 10 s per frame"),
    (1001, 10, 1 / 30, "the skeleton has 1001 joints; at most 1000"),
    (3, 2001, 1 / 30, "the clip is 2001 frames at 30 fps; at most 2000"),
    (3, 8200, 1 / 120, "the clip is 2051 frames at 30 fps; at most 2000"),  # counted after resampling
])
def test_clips_beyond_the_caps_are_refused_in_one_line_before_any_work(tmp_path, capsys, joints, frames,
                                                                        frame_time, expected):
    clip = tmp_path / "big.bvh"
    clip.write_text(_star_bvh(joints, frames, frame_time))
    err = _refused(["train", str(clip), "--out", str(tmp_path / "m"), *TINY], capsys)
    assert expected in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.bvh"]


@pytest.mark.parametrize("exchange", [True, False])
def test_swap_in_replaces_a_folder_whole_with_or_without_an_atomic_exchange(tmp_path, monkeypatch, exchange):
    from trainer import io_utils

    if not exchange:  # a file system without renameat2's exchange: two renames
        monkeypatch.setattr(io_utils, "_exchange", lambda a, b: False)
    old, new = tmp_path / "m", tmp_path / ".m.training"
    old.mkdir()
    (old / "model.onnx").write_text("old")
    (old / "notes.txt").write_text("kept")
    new.mkdir()
    (new / "model.onnx").write_text("new")
    io_utils.carry_over(old, new, skip={"model.onnx"})
    io_utils.swap_in(new, old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m"]
    assert (old / "model.onnx").read_text() == "new" and (old / "notes.txt").read_text() == "kept"

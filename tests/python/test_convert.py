"""`python -m trainer convert IN.bvh OUT.bvh [--fps N] [--up y|z] [--representation ...]
[--root-encoding ...]` through a subprocess: good files, a malformed one, a missing one, --help."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
from conftest import REPO, corpus_motion, corpus_path, same_hierarchy

from trainer.motion.bvh import read_bvh
from trainer.motion.fk import motion_positions
from trainer.motion.resample import resample


def convert(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trainer", "convert", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=300)


def one_error_line(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 1, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_round_trip_of_a_good_file(tmp_path):
    name = "ganimator/normal.bvh"
    out = tmp_path / "out.bvh"
    r = convert(corpus_path(name), out)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"wrote {out}: 360 frames") and len(r.stdout.strip().splitlines()) == 1
    m, back = corpus_motion(name), read_bvh(out)
    same_hierarchy(m.skeleton, back.skeleton)
    assert back.frame_time == m.frame_time
    assert np.abs(motion_positions(back) - motion_positions(m)).max() < 1e-4 * m.skeleton.rest_size()
    assert [p.name for p in tmp_path.iterdir()] == ["out.bvh"]  # atomic: no temporary file left


def test_resample_up_axis_and_layout_options(tmp_path):
    name = "AnimatedDrawings/zombie.bvh"
    out = tmp_path / "zombie_24.bvh"
    r = convert(corpus_path(name), out, "--fps", 24, "--up", "z", "--representation", "euler", "--root-encoding", "world")
    assert r.returncode == 0, r.stderr
    assert "Z-up" in r.stdout and "euler, world" in r.stdout
    ref = resample(corpus_motion(name), 24)
    back = read_bvh(out)
    assert back.num_frames == ref.num_frames and back.frame_time == 1 / 24
    assert np.abs(motion_positions(back) - motion_positions(ref)).max() < 1e-4 * ref.skeleton.rest_size()


def test_malformed_file_exits_1_with_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\nMOTION\n")
    out = tmp_path / "out.bvh"
    line = one_error_line(convert(bad, out))
    assert f"{bad}:4:" in line and "expected 3" in line
    assert not out.exists()
    out.write_text("old")  # an existing output is left alone too
    one_error_line(convert(bad, out))
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh", "out.bvh"]


def test_missing_file_and_bad_rate(tmp_path):
    out = tmp_path / "out.bvh"
    assert "no such file" in one_error_line(convert(tmp_path / "nope.bvh", out))
    assert "--fps" in one_error_line(convert(corpus_path("bvhio/example.bvh"), out, "--fps", -5))
    assert not out.exists()


def test_help():
    r = subprocess.run([sys.executable, "-m", "trainer", "convert", "--help"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0
    for flag in ("IN.bvh", "OUT.bvh", "--fps", "--up", "--representation", "--root-encoding"):
        assert flag in r.stdout


def test_an_output_that_is_the_input_is_refused_and_the_input_kept(tmp_path):
    from trainer.contract.vectors import small_motion
    from trainer.motion.bvh import save_bvh

    clip = tmp_path / "clip.bvh"
    save_bvh(small_motion(20), clip)
    before = clip.read_bytes()
    (tmp_path / "link.bvh").symlink_to(clip)
    for same in (clip, tmp_path / "." / "clip.bvh", tmp_path / "link.bvh"):
        assert "is the input file" in one_error_line(convert(clip, same))
    assert clip.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["clip.bvh", "link.bvh"]

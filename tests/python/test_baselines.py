"""trainer.evaluation.baselines and the eval command's logic (trainer.evaluation.scoring) without a model."""
import json

import numpy as np
import pytest

from test_metrics import make_walker
from trainer.__main__ import main
from trainer.evaluation.baselines import copy_baseline, recut_baseline
from trainer.evaluation.scoring import COLUMNS, evaluate, format_table
from trainer.errors import UserError
from trainer.motion.features import heading_angle
from trainer.motion.metrics import root_heading_axis
from trainer.motion.motion import local_transforms


def test_copy_baseline_is_n_independent_copies():
    m = make_walker(frames=60)
    out = copy_baseline(m, 3)
    assert len(out) == 3 and all(np.array_equal(c.data, m.data) for c in out)
    out[0].data[:] = 0.0
    assert np.abs(m.data).sum() > 0 and np.abs(out[1].data).sum() > 0


def _root_steps(m, axis):
    trans, rots = local_transforms(m)
    step = np.linalg.norm(np.diff(trans[:, 0, [0, 2]], axis=0), axis=1)  # planar (Y-up)
    turn = np.angle(np.exp(1j * np.diff(heading_angle(rots[:, 0], axis, 1))))
    return step, turn


def test_recut_is_made_of_input_frames_with_a_continuous_root():
    m = make_walker(frames=200, turn=0.03)
    axis = root_heading_axis(m, 1)
    in_step, in_turn = _root_steps(m, axis)
    for r in recut_baseline(m, 4, seed=3):
        assert r.num_frames == m.num_frames and r.frame_time == m.frame_time
        # every non-root channel row is an input frame's, exactly
        rest_in, rest_out = m.data[:, 6:], r.data[:, 6:]
        match = (rest_out[:, None, :] == rest_in[None, :, :]).all(axis=2)
        assert match.any(axis=1).all()
        # across cuts the root keeps a step and a turn that the input itself has somewhere
        step, turn = _root_steps(r, axis)
        assert step.max() <= in_step.max() + 1e-9 and step.min() >= in_step.min() - 1e-9
        assert np.abs(turn).max() <= np.abs(in_turn).max() + 1e-9
        # and heights are the input's
        assert np.isin(np.round(r.data[:, 1], 9), np.round(m.data[:, 1], 9)).all()


def test_recut_segments_have_the_requested_durations():
    m = make_walker(frames=300)
    r = recut_baseline(m, 1, seconds_range=(1.0, 1.0), seed=0)[0]
    # the non-root channels jump to another input frame exactly every 30 frames (1 s at 30 fps)
    src = [int(np.flatnonzero((m.data[:, 6:] == row).all(axis=1))[0]) for row in r.data[:, 6:]]
    jumps = [i for i in range(1, len(src)) if src[i] != src[i - 1] + 1]
    assert all(j % 30 == 0 for j in jumps) and len(jumps) >= 5


def test_recut_length_and_seed():
    m = make_walker(frames=120)
    a = recut_baseline(m, 2, seed=5, frames=300)
    assert [x.num_frames for x in a] == [300, 300]
    assert np.array_equal(a[0].data, recut_baseline(m, 2, seed=5, frames=300)[0].data)
    assert not np.array_equal(a[0].data, a[1].data)
    assert not np.array_equal(a[0].data, recut_baseline(m, 1, seed=6, frames=300)[0].data)


def test_recut_refuses_a_clip_too_short_for_its_segments():
    with pytest.raises(UserError, match="too short"):
        recut_baseline(make_walker(frames=20), 1, seconds_range=(1.0, 3.0))


def test_evaluate_scores_every_job_and_prints_a_table():
    m = make_walker(frames=120)
    calls = []

    def fake_generate(n, frames):  # stands in for the model: re-cuts at the asked length
        calls.append((n, frames))
        return recut_baseline(m, n, seed=9, frames=frames)

    rows = evaluate(m, fake_generate, 2, seed=1, baselines=True, progress=False)
    assert calls == [(2, 120), (2, 240)]
    assert [(r["name"], r["length"], r["frames"]) for r in rows] == [
        ("model", "1x", 120), ("model", "2x", 240), ("copy", "1x", 120), ("recut", "1x", 120), ("recut", "2x", 240)]
    copy_row = rows[2]
    assert copy_row["coverage"] == 1.0 and copy_row["diversity_score"] == 0.0
    table = format_table(rows).splitlines()
    assert len(table) == 2 + len(rows)
    assert all(title in table[0] for _, title, _ in COLUMNS)
    assert table[4].split()[:3] == ["copy", "1x", "120"] and table[4].split()[3] == "1.000"
    json.dumps(rows)  # plain floats and strings only


def test_eval_command_names_a_missing_model(tmp_path, capsys):
    assert main(["eval", str(tmp_path / "nowhere"), "x.bvh"]) == 1
    assert "manifest.json" in capsys.readouterr().err

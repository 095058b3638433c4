"""Foot locking (trainer/motion/contacts.py, ik.py, footlock.py) and its golden vectors."""
import json
from pathlib import Path

import numpy as np
import pytest

from trainer.contract.vectors import VECTORS_DIR
from trainer.contract.vectors_footlock import creature_motion, folded_reference, footlock_vectors
from trainer.motion.bvh import parse_bvh, read_bvh, write_bvh
from trainer.motion.contacts import find_feet, planted_frames
from trainer.motion.fk import motion_positions
from trainer.motion.footlock import contact_path, foot_lock, hold_offsets, leash_pass
from trainer.motion.ik import chain_rotations, fabrik, keep_bend, swing
from trainer.motion.motion import Motion

from conftest import CORPUS_NAMES, corpus_motion

ROOT = Path(__file__).resolve().parents[2]


def test_committed_vectors_match_the_code():
    committed = json.loads((VECTORS_DIR / "footlock.json").read_text())
    fresh = json.loads(json.dumps(footlock_vectors()))
    assert committed["feet"] == fresh["feet"]
    assert committed["planted"] == fresh["planted"]
    assert committed["report"] == fresh["report"]
    assert committed["unchanged"] == fresh["unchanged"]
    for key in ("offsets", "locked_points", "locked_rotations_6d"):
        np.testing.assert_allclose(np.array(committed[key]), np.array(fresh[key]), rtol=1e-8, atol=1e-8, err_msg=key)
    assert committed["z_up"]["report"] == fresh["z_up"]["report"]
    for key in ("reference", "motion", "locked_points"):
        np.testing.assert_allclose(np.array(committed["z_up"][key]), np.array(fresh["z_up"][key]), rtol=1e-8, atol=1e-8,
                                   err_msg=f"z_up {key}")


def _chain(n, seed=0):
    Q = np.cumsum(np.random.default_rng(seed).normal(size=(n, 3)), axis=0)
    return Q, np.linalg.norm(np.diff(Q, axis=0), axis=-1)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_fabrik_reaches_a_reachable_target_and_keeps_every_length(n):
    Q, L = _chain(n, n)
    target = Q[0] + 0.6 * L.sum() * np.array([0.6, -0.8, 0.0])
    out = fabrik(Q[None], L[None], target[None])[0]
    assert np.allclose(out[0], Q[0])
    assert np.linalg.norm(out[-1] - target) <= 1e-6 * L.sum() * 1.01
    assert np.allclose(np.linalg.norm(np.diff(out, axis=0), axis=-1), L, rtol=1e-9)


def test_fabrik_points_straight_at_a_target_out_of_reach_and_never_nans():
    Q, L = _chain(4, 1)
    target = Q[0] + 3.0 * L.sum() * np.array([0.0, 0.0, 1.0])
    out = fabrik(Q[None], L[None], target[None])[0]
    assert np.allclose(out[-1], Q[0] + L.sum() * np.array([0.0, 0.0, 1.0]))
    degenerate = np.zeros((1, 3, 3))  # every joint on the top, zero lengths, target on the top
    assert np.all(np.isfinite(fabrik(degenerate, np.zeros((1, 2)), np.zeros((1, 3)))))
    assert np.all(np.isfinite(swing(np.zeros((1, 3)), np.ones((1, 3)))))


def test_keep_bend_keeps_the_knee_on_its_side():
    Q = np.array([[[0.0, 0.0, 0.0], [0.0, -1.0, 0.3], [0.0, -2.0, 0.0]]])  # knee forward (+z)
    L = np.linalg.norm(np.diff(Q[0], axis=0), axis=-1)[None]
    flipped = Q.copy()
    flipped[0, 1, 2] = -0.3
    out = keep_bend(fabrik(flipped, L, np.array([[0.0, -1.8, 0.1]])), np.array([[0.0, 0.0, 1.0]]))
    assert out[0, 1, 2] > 0.2
    assert np.allclose(np.linalg.norm(np.diff(out[0], axis=0), axis=-1), L[0])


def test_chain_rotations_put_the_joints_at_the_solved_positions():
    solved = np.array([[[0.0, 0.0, 0.0], [0.0, -0.8, 0.6], [0.0, -1.6, 0.0]]])
    local = np.broadcast_to(np.eye(3), (1, 3, 3, 3)).copy()
    end = np.eye(3)[None]
    out = chain_rotations(np.eye(3)[None], local, np.array([[[0.0, -1.0, 0.0], [0.0, -1.0, 0.0]]]), end, solved)
    G0 = out[0, 0]
    G1 = G0 @ out[0, 1]
    assert np.allclose(G0 @ [0, -1, 0], solved[0, 1])
    assert np.allclose(solved[0, 1] + G1 @ [0, -1, 0], solved[0, 2])
    assert np.allclose(G1 @ out[0, 2], end[0])  # the foot keeps its global rotation


def test_lock_holds_planted_tips_and_touches_only_the_legs():
    ref, walk = creature_motion(False), creature_motion(True)
    locked, report = foot_lock(walk, ref, leash=100.0)  # no leash: every planted tip held
    assert report.applied and report.legs == 3
    skel = walk.skeleton
    feet, _ = find_feet(skel, motion_positions(ref), 1, ref.fps)
    legs = {j for leg in feet.legs for j in leg.chain}
    starts = skel.channel_offsets()
    for j in range(skel.num_joints):
        cols = slice(starts[j], starts[j] + len(skel.channels[j]))
        if j not in legs:
            assert np.array_equal(locked.data[:, cols], walk.data[:, cols]), skel.names[j]
    before, after = motion_positions(walk), motion_positions(locked)
    masks = planted_frames(before, feet, walk.fps)
    raw = held = 0.0
    for leg, m in zip(feet.legs, masks):
        for i, k in enumerate(leg.points):
            both = m[:-1, i] & m[1:, i]
            raw += np.linalg.norm(np.diff(before[:, k][:, [0, 2]], axis=0), axis=-1)[both].sum()
            held += np.linalg.norm(np.diff(after[:, k][:, [0, 2]], axis=0), axis=-1)[both].sum()
    assert raw > 10.0 and held < 0.05 * raw
    assert np.all(np.isfinite(locked.data))
    back = parse_bvh(write_bvh(locked))  # the locked motion is a valid Motion that writes to BVH
    assert np.abs(motion_positions(back) - after).max() < 1e-3


def test_leash_bounds_how_far_a_leg_is_pulled():
    ref, walk = creature_motion(False), creature_motion(True)
    feet, _ = find_feet(walk.skeleton, motion_positions(ref), 1, ref.fps)
    move = []
    for leash in (0.1, 1.0):
        locked, _ = foot_lock(walk, ref, leash=leash)
        d = np.linalg.norm(motion_positions(locked) - motion_positions(walk), axis=-1)
        move.append(d[:, [leg.chain[-1] for leg in feet.legs]].max())
    assert move[0] <= 0.1 * feet.threshold * 1.05 < move[1]


def test_a_foot_drifting_one_way_is_held_from_both_ends_of_the_leash():
    """A contact whose point drifts 3 leashes along x: the forward pass alone holds it for one
    leash and slides 2; the path taken (the backward pass) slides 1, is held still for the two
    thirds of the contact it can reach, and never trails by more than the leash."""
    q = np.zeros((31, 3))
    q[:, 0] = np.linspace(0.0, 3.0, 31)
    slide = lambda path: np.linalg.norm(np.diff(path, axis=0), axis=-1).sum()  # noqa: E731
    assert slide(leash_pass(q, q[0], 1.0)) == pytest.approx(2.0, abs=1e-9)
    path = contact_path(q, q[0], 1.0)
    assert slide(path) == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.norm(path - q, axis=-1).max() <= 1.0 + 1e-12
    assert np.allclose(path[10:], [2.0, 0.0, 0.0]) and np.allclose(path[0], [1.0, 0.0, 0.0])


def test_hold_offsets_blend_in_before_a_contact_and_out_after_it():
    F, B = 30, 3
    p = np.zeros((F, 1, 3))
    p[:, 0, 0] = 0.1 * np.arange(F)  # sliding 0.1 a frame
    planted = np.zeros((F, 1), dtype=bool)
    planted[10:20] = True
    offset, weight = hold_offsets(p, planted, B, 0.5)
    ramp = [1 - k / (B + 1) for k in (3, 2, 1)]
    assert np.allclose(weight[7:10], ramp) and np.allclose(weight[20:23], ramp[::-1])
    assert np.all(weight[10:20] == 1.0) and np.all(weight[:7] == 0.0) and np.all(weight[23:] == 0.0)
    assert np.linalg.norm(offset, axis=-1).max() <= 0.5 + 1e-12  # within the leash, blending too
    held = p[10:20, 0] + offset[10:20]
    assert np.linalg.norm(np.diff(held, axis=0), axis=-1).sum() < 0.5 * 0.1 * 9  # slides less than half as far


def test_bad_cases_say_why_and_leave_the_motion_unchanged():
    ref, walk = creature_motion(False), creature_motion(True)
    flying = creature_motion(True, up_shift=30.0)
    for motion, reference, kw, words in [
        (walk, folded_reference(), {}, "no limb end comes near the ground"),
        (walk, walk, {}, "stands still"),
        (flying, ref, {}, "no foot is ever planted"),
    ]:
        out, report = foot_lock(motion, reference, **kw)
        assert out is motion and not report.applied
        assert words in report.message and "\n" not in report.message


def test_a_z_up_clip_locks_as_the_same_clip_turned_y_up():
    """Heights along the up axis, everything else vectors: the creature turned Z-up (offsets, root
    path and every rotation turned) locked with up axis 2 is the Y-up lock turned the same way."""
    from trainer.contract.vectors_footlock import Z_UP, turned_z_up

    ref, walk = creature_motion(False), creature_motion(True)
    locked, report = foot_lock(walk, ref, up_axis=1)
    locked_z, report_z = foot_lock(turned_z_up(walk), turned_z_up(ref), up_axis=2)
    assert report_z.applied and report_z.message == report.message
    after, after_z = motion_positions(locked), motion_positions(locked_z)
    assert np.abs(after - motion_positions(walk)).max() > 1.0  # the lock moved the legs ...
    assert np.abs(after_z - after @ Z_UP.T).max() < 1e-9  # ... and the Z-up one moved them the same, turned
    wrong, _ = foot_lock(turned_z_up(walk), turned_z_up(ref), up_axis=1)  # heights along Y: other feet
    assert np.abs(motion_positions(wrong) - after_z).max() > 1.0


def test_toes_on_one_foot_make_one_foot_whose_leg_bends_above_the_ankle():
    ref = creature_motion(False)
    skel = ref.skeleton
    feet, _ = find_feet(skel, motion_positions(ref), 1, ref.fps)
    left = feet.legs[0]
    assert [skel.names[j] for j in left.chain] == ["LHip", "LKnee", "LAnkle"]
    assert len(left.points) == 2  # the End Sites of LToeA2 and LToeB2
    assert [len(leg.chain) for leg in feet.legs] == [3, 3, 5]


def test_the_bundled_spider_has_eight_legs_of_three_segments():
    clip = read_bvh(ROOT / "web" / "public" / "models" / "spider" / "clip.bvh")
    feet, why = find_feet(clip.skeleton, motion_positions(clip), 1, clip.fps)
    assert why == "" and len(feet.legs) == 8
    assert all(len(leg.chain) == 4 and clip.skeleton.names[leg.chain[-1]].endswith("Tarsus") for leg in feet.legs)
    short = Motion(clip.skeleton, clip.data[:60], clip.frame_time)
    locked, report = foot_lock(short, clip)
    assert report.applied and np.all(np.isfinite(locked.data))


def test_sample_command_locks_feet_by_default_and_not_with_no_foot_lock(tmp_path, capsys):
    from trainer.__main__ import main

    spider = ROOT / "web" / "public" / "models" / "spider"
    args = ["sample", str(spider), "--n", "1", "--seconds", "3", "--steps", "4", "--variety", "1"]
    assert main(args + ["--out", str(tmp_path / "on")]) == 0
    said = capsys.readouterr().out
    assert "foot locking: 8 feet" in said and said.count("foot locking") == 1
    assert main(args + ["--no-foot-lock", "--out", str(tmp_path / "off")]) == 0
    assert "foot locking" not in capsys.readouterr().out
    on, off = read_bvh(tmp_path / "on" / "sample_00.bvh"), read_bvh(tmp_path / "off" / "sample_00.bvh")
    assert np.array_equal(on.data[:, :6], off.data[:, :6])  # the root is untouched
    assert np.abs(on.data - off.data).max() > 1e-3  # the legs are not


def test_eval_command_scores_the_samples_as_generated_and_with_their_feet_locked(tmp_path, capsys):
    from trainer.__main__ import main

    spider = ROOT / "web" / "public" / "models" / "spider"
    clip = read_bvh(spider / "clip.bvh")
    short = tmp_path / "clip.bvh"
    short.write_text(write_bvh(Motion(clip.skeleton, clip.data[:90], clip.frame_time)))
    out = tmp_path / "eval.json"
    assert main(["eval", str(spider), str(short), "--n", "2", "--steps", "2", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["name"], r["length"]) for r in rows] == [("model", "1x"), ("model", "2x"),
                                                         ("model, feet locked", "1x"), ("model, feet locked", "2x")]
    assert rows[2]["skate_ratio"] != rows[0]["skate_ratio"]
    assert "foot locking: 8 feet" in capsys.readouterr().out


@pytest.mark.parametrize("name", CORPUS_NAMES)
def test_every_corpus_clip_locked_against_itself_stays_finite_and_slides_no_more(name):
    """Any skeleton and frame rate of ../shared/bvh (a crab, a chicken, humans at 30 to 120 fps, a
    one-joint cup): the clip locked against itself keeps its root and every joint off the legs, has
    no NaN, and its feet slide no more than before (the skate metric, locked over as it was)."""
    from trainer.motion.features import detect_up_axis
    from trainer.motion.metrics import metric_positions, skate_ratio

    clip = corpus_motion(name)
    if clip.num_frames < 2:
        pytest.skip("a clip of one frame has no motion to lock")
    locked, report = foot_lock(clip, clip)
    assert np.all(np.isfinite(locked.data)) and "\n" not in report.message
    if not report.applied:
        assert locked is clip
        return
    up = detect_up_axis(clip)
    feet, _ = find_feet(clip.skeleton, motion_positions(clip), up, clip.fps)
    legs = {j for leg in feet.legs for j in leg.chain}
    starts = clip.skeleton.channel_offsets()
    for j in range(clip.skeleton.num_joints):
        if j not in legs:
            cols = slice(starts[j], starts[j] + len(clip.skeleton.channels[j]))
            assert np.array_equal(locked.data[:, cols], clip.data[:, cols])
    if clip.fps < 10:  # traj-example.bvh, 1 fps: no animation rate (the trainer refuses it); 30-fps resampling blurs a lock
        return
    before = metric_positions(clip)
    ratio = skate_ratio(before, [metric_positions(locked)], up)
    assert np.isnan(ratio) or ratio <= 1.0 + 1e-6, f"{name}: {report.message}; skate {ratio:.3f}"

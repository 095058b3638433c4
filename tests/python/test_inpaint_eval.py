"""trainer/evaluation/editing_measures.py: the measures of docs/editing.md on hand-made motions."""
import numpy as np
import pytest

from trainer.contract.vectors import small_motion
from trainer.evaluation import editing_measures as em
from trainer.evaluation.editing_eval import edits, limb
from trainer.motion.metrics import mean_jitter
from trainer.motion.motion import Motion


def test_piece_fidelity_is_blind_to_a_rigid_ground_motion_and_sees_a_changed_pose():
    m = small_motion(20)
    pos, _, th = em.track(m, [0.0, 0.0, 1.0], 1)
    # the same piece turned by 0.7 rad about up and moved on the ground
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    moved = pos @ R.T + np.array([3.0, 0.0, -2.0])
    pose, path = em.piece_fidelity((moved, th + 0.7), (pos, th), 4, 4, 8, 1)
    assert pose < 1e-12 and path < 1e-12
    bent = moved.copy()
    bent[6, 3, 1] += 0.01  # up: the same in any heading
    assert em.piece_fidelity((bent, th + 0.7), (pos, th), 4, 4, 8, 1)[0] == pytest.approx(0.01, rel=1e-6)


def test_joins_jitter_and_path_distance():
    fixed = np.array([1, 1, 0, 0, 0, 1, 1, 1, 0], bool)
    assert em.join_pairs(fixed) == [1, 4, 7]
    pos = np.zeros((5, 2, 3))
    pos[:, :, 0] = np.array([0.0, 1.0, 2.0, 4.0, 6.0])[:, None]
    np.testing.assert_allclose(em.frame_change(pos), [1, 1, 2, 2])
    s, n = mean_jitter(pos, np.array([0, 0, 1, 0, 0], bool))  # the one acceleration centred on frame 2
    assert (s, n) == (2.0, 2)
    poly = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    d = em.distance_to_polyline(np.array([[1.0, 5.0], [5.0, 12.0], [0.0, 0.0], [-3.0, -4.0]]), poly)
    np.testing.assert_allclose(d, [1.0, 2.0, 0.0, 5.0])


def test_the_edits_fit_the_clip_and_the_limb_is_a_subtree():
    m = small_motion(48)
    names = list(m.skeleton.names)
    assert limb({"parents": m.skeleton.parents.tolist()}) in range(1, 5)
    from trainer.learn.edit_request import parse_keep
    from trainer.learn.inpaint import check_pieces

    for e in edits(48, 1 / 30, True, True, names, 1):
        if "keep" in e:
            check_pieces([parse_keep(k) for k in e["keep"]], 1 / 30, 48, e["frames"])  # raises when a piece is off
    assert [e["name"] for e in edits(48, 1 / 30, False, True, names, 1)][:3] == ["in-between", "extension", "keyframes"]
    assert isinstance(m, Motion)


def test_next_steps_are_the_steps_after_each_join_on_the_generated_side():
    fixed = np.zeros(20, bool)
    fixed[:5], fixed[10], fixed[17:] = True, True, True  # a run ends at 4, a keyframe at 10, a run starts at 17
    assert em.join_pairs(fixed) == [4, 9, 10, 16]
    # after 4: step 5 -> 6; before the keyframe: 8 -> 9; after it: 11 -> 12; before 17: 15 -> 16
    assert em.next_steps(fixed) == [5, 8, 11, 15]
    one = np.array([True, False, True])  # a one-frame gap has no next step on either side
    assert em.next_steps(one) == []

"""Forward kinematics (trainer/motion/fk.py): a hand-computed chain, scipy on a random tree, End Sites,
the rest pose, and position channels on non-root joints."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from trainer.motion.bvh import parse_bvh
from trainer.motion.fk import end_site_positions, fk, motion_positions
from trainer.motion.motion import Motion, Skeleton, local_transforms, rest_positions

CHAIN = """HIERARCHY
ROOT root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT a
  {
    OFFSET 0 2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT b
    {
      OFFSET 1 0 0
      CHANNELS 3 Xrotation Yrotation Zrotation
      End Site
      {
        OFFSET 0 0 3
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
1 2 3 90 0 0 90 0 0 90 0 0
0 0 0 0 0 0 0 0 0 0 0 0
"""


def test_hand_computed_chain():
    """Frame 0: root at (1,2,3) turned 90 about Y, a turned 90 about Z, b 90 about X.
    a = (1,2,3) + Ry(0,2,0) = (1,4,3); b = a + Ry Rz (1,0,0) = a + (0,1,0) = (1,5,3);
    End Site = b + Ry Rz Rx (0,0,3) = b + (0,0,-3) = (1,5,0). Frame 1 is the rest pose."""
    m = parse_bvh(CHAIN)
    pos = motion_positions(m)
    assert pos.shape == (2, 4, 3)
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [1, 4, 3], [1, 5, 3], [1, 5, 0]], atol=1e-12)
    np.testing.assert_allclose(pos[1], [[0, 0, 0], [0, 2, 0], [1, 2, 0], [1, 2, 3]], atol=1e-12)
    np.testing.assert_allclose(pos[1], rest_positions(m.skeleton), atol=1e-12)
    trans, rots = local_transforms(m)
    _, glob = fk(m.skeleton.parents, trans, rots)
    expect = Rotation.from_euler("YZX", [90, 90, 90], degrees=True).as_matrix()  # Ry Rz Rx
    np.testing.assert_allclose(glob[0, 2], expect, atol=1e-12)
    assert motion_positions(m, end_sites=False).shape == (2, 3, 3)


def random_tree(J: int, rng) -> np.ndarray:
    return np.array([-1] + [int(rng.integers(0, j)) for j in range(1, J)])


def test_random_tree_matches_scipy():
    rng = np.random.default_rng(3)
    J, F = 15, 6
    parents = random_tree(J, rng)
    trans = rng.normal(0, 5, size=(F, J, 3))
    rs = [Rotation.random(F, random_state=100 + j) for j in range(J)]
    rots = np.stack([r.as_matrix() for r in rs], axis=1)
    pos, glob = fk(parents, trans, rots)
    g_ref, p_ref = [None] * J, [None] * J
    for j in range(J):
        p = parents[j]
        if p < 0:
            g_ref[j], p_ref[j] = rs[j], trans[:, j]
        else:
            g_ref[j] = g_ref[p] * rs[j]
            p_ref[j] = p_ref[p] + g_ref[p].apply(trans[:, j])
    np.testing.assert_allclose(pos, np.stack(p_ref, axis=1), atol=1e-10)
    np.testing.assert_allclose(glob, np.stack([g.as_matrix() for g in g_ref], axis=1), atol=1e-12)


def test_end_sites_follow_their_joint():
    rng = np.random.default_rng(5)
    skel = Skeleton(["r", "a", "b"], np.array([-1, 0, 0]), rng.normal(size=(3, 3)),
                    [["Xrotation", "Yrotation", "Zrotation"]] * 3,
                    end_sites={1: np.array([0.0, 1.0, 0.0]), 2: np.array([2.0, 0.0, -1.0])})
    data = rng.uniform(-180, 180, size=(4, 9))
    m = Motion(skel, data, 1 / 30)
    trans, rots = local_transforms(m)
    pos, glob = fk(skel.parents, trans, rots)
    ends = end_site_positions(skel, pos, glob)
    assert ends.shape == (4, 2, 3)
    for e, j in enumerate([1, 2]):
        np.testing.assert_allclose(ends[:, e], pos[:, j] + glob[:, j] @ skel.end_sites[j], atol=1e-12)
    np.testing.assert_allclose(motion_positions(m)[:, 3:], ends)
    none = Skeleton(["r"], np.array([-1]), np.zeros((1, 3)), [["Xposition"]])
    assert end_site_positions(none, pos[:, :1], glob[:, :1]).shape == (4, 0, 3)


def test_position_channels_replace_the_offset_only_on_their_axes():
    skel = Skeleton(["r", "a"], np.array([-1, 0]), np.array([[0.0, 0, 0], [1.0, 2.0, 3.0]]),
                    [["Xrotation", "Yrotation", "Zrotation"], ["Yposition"]])
    m = Motion(skel, np.array([[0.0, 0.0, 90.0, 7.0]]), 1.0)
    pos = motion_positions(m)
    # a's local translation is (1, 7, 3), turned 90 about Z: (-7, 1, 3).
    np.testing.assert_allclose(pos[0, 1], [-7, 1, 3], atol=1e-12)

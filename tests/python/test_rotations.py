"""trainer/motion/rotations.py against scipy.spatial.transform.Rotation (intrinsic, uppercase orders):
Euler (all 6 Tait-Bryan orders, degrees) <-> matrix <-> quaternion <-> 6D, near gimbal lock
too, and matrix_to_euler_continuous."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from trainer.motion import rotations as rot

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
RNG = np.random.default_rng(7)


def random_euler(n: int) -> np.ndarray:
    a = RNG.uniform(-180, 180, size=(n, 3))
    a[:, 1] = RNG.uniform(-90, 90, size=n)
    return a


def near_lock(n: int) -> np.ndarray:
    """Middle angles at and within 1e-7..1 degree of +-90."""
    a = random_euler(n)
    eps = np.concatenate([[0.0], 10.0 ** -RNG.uniform(0, 7, size=n - 1)])
    a[:, 1] = np.where(RNG.random(n) < 0.5, 90 - eps, -90 + eps)
    return a


def wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat()  # scipy: (x, y, z, w)
    q = np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return np.where(q[..., :1] < 0, -q, q)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_matches_scipy_intrinsic(order):
    a = np.concatenate([random_euler(200), near_lock(50)])
    ours = rot.euler_to_matrix(a, order)
    ref = Rotation.from_euler(order, a, degrees=True).as_matrix()
    assert np.abs(ours - ref).max() < 1e-12


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_round_trip_and_range(order):
    a = random_euler(300)
    R = rot.euler_to_matrix(a, order)
    e = rot.matrix_to_euler(R, order)
    assert np.all(np.abs(e[:, 1]) <= 90) and np.all(np.abs(e) <= 180 + 1e-9)
    np.testing.assert_allclose(e, a, atol=1e-8)  # inside the principal range the angles come back
    ref = Rotation.from_matrix(R).as_euler(order, degrees=True)
    np.testing.assert_allclose(e, ref, atol=1e-7)


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_near_gimbal_lock_reproduces_the_matrix(order):
    a = near_lock(300)
    R = rot.euler_to_matrix(a, order)
    e = rot.matrix_to_euler(R, order)
    assert np.all(np.isfinite(e))
    assert np.abs(rot.euler_to_matrix(e, order) - R).max() < 1e-7


@pytest.mark.parametrize("order", ORDERS)
def test_single_and_two_axis_orders(order):
    a = random_euler(20)
    for k in (1, 2):
        ref = Rotation.from_euler(order[:k], a[:, :k], degrees=True).as_matrix()
        assert np.abs(rot.euler_to_matrix(a[:, :k], order[:k]) - ref).max() < 1e-12


def test_bad_orders_are_refused():
    for order in ["XXY", "XY", "ABC", "xyz"]:
        with pytest.raises(ValueError, match="rotation order"):
            rot.matrix_to_euler(np.eye(3), order)


def test_axis_angle_matrix_matches_scipy():
    ang = RNG.uniform(-7, 7, size=50)
    for axis in range(3):
        v = np.zeros((50, 3))
        v[:, axis] = ang
        assert np.abs(rot.axis_angle_matrix(axis, ang) - Rotation.from_rotvec(v).as_matrix()).max() < 1e-12


def test_quaternions_match_scipy():
    r = Rotation.random(500, random_state=1)
    R = r.as_matrix()
    q = rot.matrix_to_quat(R)
    assert np.all(q[:, 0] >= 0) and np.allclose(np.linalg.norm(q, axis=-1), 1)
    assert np.abs(q - wxyz(r)).max() < 1e-12
    assert np.abs(rot.quat_to_matrix(q) - R).max() < 1e-12
    assert np.abs(rot.quat_to_matrix(3.0 * q) - R).max() < 1e-12  # normalized first


def test_quaternion_of_half_turns_and_identity():
    """The four branches of matrix_to_quat: 180 degree turns about each axis, and the identity."""
    R = np.stack([np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])])
    q = rot.matrix_to_quat(R)
    np.testing.assert_allclose(np.abs(q), np.eye(4), atol=1e-15)
    assert np.abs(rot.quat_to_matrix(q) - R).max() < 1e-15


def test_quat_continuous_removes_sign_flips():
    r = Rotation.from_rotvec(np.linspace(0, 3, 100)[:, None] * np.array([[0.3, 1.0, -0.5]]))
    q = wxyz(r)
    q[::3] *= -1
    c = rot.quat_continuous(q)
    assert np.all(np.sum(c[1:] * c[:-1], axis=-1) > 0)
    assert np.abs(rot.quat_to_matrix(c) - r.as_matrix()).max() < 1e-12
    q2 = np.stack([q, -q], axis=1)  # time on axis 0, two tracks
    assert np.all(np.sum(rot.quat_continuous(q2)[1:] * rot.quat_continuous(q2)[:-1], axis=-1) > 0)


def test_slerp_matches_scipy():
    r = Rotation.random(2, random_state=3)
    u = np.linspace(0, 1, 11)
    ref = Slerp([0, 1], r)(u).as_matrix()
    q = rot.matrix_to_quat(r.as_matrix())
    ours = rot.quat_to_matrix(rot.quat_slerp(np.broadcast_to(q[0], (11, 4)), np.broadcast_to(-q[1], (11, 4)), u))
    assert np.abs(ours - ref).max() < 1e-12  # -q[1]: the shorter arc is taken whatever the signs


def test_slerp_of_nearly_equal_quaternions_is_finite():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = rot.matrix_to_quat(rot.axis_angle_matrix(1, 1e-12))
    out = rot.quat_slerp(q0, q1, np.array(0.5))
    assert np.all(np.isfinite(out)) and np.isclose(np.linalg.norm(out), 1)


def test_6d_round_trip_and_gram_schmidt():
    R = Rotation.random(200, random_state=4).as_matrix()
    d = rot.matrix_to_6d(R)
    assert d.shape == (200, 6) and np.array_equal(d[:, :3], R[:, :, 0]) and np.array_equal(d[:, 3:], R[:, :, 1])
    assert np.abs(rot.sixd_to_matrix(d) - R).max() < 1e-12
    noisy = 2.5 * d + RNG.normal(0, 0.05, d.shape)
    M = rot.sixd_to_matrix(noisy)
    assert np.abs(M @ np.swapaxes(M, -1, -2) - np.eye(3)).max() < 1e-12
    assert np.allclose(np.linalg.det(M), 1)
    # The first column keeps the direction of the first three numbers.
    c0 = noisy[:, :3] / np.linalg.norm(noisy[:, :3], axis=-1, keepdims=True)
    assert np.abs(M[:, :, 0] - c0).max() < 1e-12


# --------------------------------------------------------------------------------------------
# matrix_to_euler_continuous
# --------------------------------------------------------------------------------------------

def sequential_reference(R, order, first=None):
    """The definition, frame by frame (the vectorized version must give the same angles)."""
    i, j, k, s = rot._order_indices(order)
    base = rot.matrix_to_euler(R, order)
    out = np.empty_like(base)
    prev = base[0] if first is None else np.asarray(first, dtype=np.float64)
    for f in range(R.shape[0]):
        e1 = base[f]
        if abs(np.cos(np.radians(e1[1]))) < 1e-6 and f > 0:
            c = prev[2]
            Rp = R[f] @ rot.axis_angle_matrix(k, np.radians(-c))
            cand = [np.array([np.degrees(np.arctan2(s * Rp[k, j], Rp[j, j])), e1[1], c])]
        else:
            cand = [e1, np.array([e1[0] + 180.0, 180.0 - e1[1], e1[2] + 180.0])]
        best, best_d = None, np.inf
        for e in cand:
            e = e - 360.0 * np.round((e - prev) / 360.0)
            d = float(np.sum((e - prev) ** 2))
            if d < best_d:
                best, best_d = e, d
        out[f] = prev = best
    return out


def smooth_path(F: int, kind: str) -> np.ndarray:
    t = np.linspace(0, 1, F)[:, None]
    a = np.cumsum(RNG.normal(0, 2, size=(F, 3)), axis=0) + 400 * t * RNG.uniform(-1, 1, 3)
    if kind == "through_lock":
        a[:, 1] = 60 + 60 * np.sin(4 * np.pi * t[:, 0])  # crosses 90 and back
    elif kind == "exact_lock":
        a[F // 3:F // 2, 1] = 90.0
    elif kind == "negative_lock":
        a[F // 4:F // 3, 1] = -90.0
    return a


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("kind", ["free", "through_lock", "exact_lock", "negative_lock"])
def test_continuous_equals_frame_by_frame_definition(order, kind):
    a = smooth_path(300, kind)
    R = rot.euler_to_matrix(a, order)
    for first in (None, a[0] + 1.0):
        ours = rot.matrix_to_euler_continuous(R, order, first)
        ref = sequential_reference(R, order, first)
        assert np.abs(ours - ref).max() < 1e-9


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("kind", ["free", "through_lock", "exact_lock"])
def test_continuous_angles_are_smooth_and_exact(order, kind):
    a = smooth_path(400, kind)
    R = rot.euler_to_matrix(a, order)
    e = rot.matrix_to_euler_continuous(R, order)
    assert np.abs(rot.euler_to_matrix(e, order) - R).max() < 1e-7
    step_in = np.abs(np.diff(a, axis=0)).max()
    # Never a 360 jump or a branch flip: steps stay as small as the input path's (which is one
    # of the candidates at every frame), with slack where gimbal lock moves a onto c.
    slack = 1e-6 if kind == "free" else 2 * step_in
    assert np.abs(np.diff(e, axis=0)).max() <= step_in + slack


def test_continuous_first_picks_the_branch():
    a = np.array([[10.0, 20.0, 30.0], [11.0, 21.0, 31.0]])
    R = rot.euler_to_matrix(a, "ZXY")
    other = np.array([190.0, 160.0, 210.0])
    shift = np.array([720.0, 0.0, -360.0])
    e = rot.matrix_to_euler_continuous(R, "ZXY", first=other + shift)
    np.testing.assert_allclose(e[0], other + shift, atol=1e-9)
    np.testing.assert_allclose(e[1], np.array([191.0, 159.0, 211.0]) + shift, atol=1e-9)


def test_continuous_unwraps_full_turns():
    a = np.stack([np.linspace(0, 1080, 500), np.zeros(500), np.linspace(0, -720, 500)], axis=-1)
    e = rot.matrix_to_euler_continuous(rot.euler_to_matrix(a, "YXZ"), "YXZ")
    np.testing.assert_allclose(e, a, atol=1e-8)


def test_continuous_on_empty_and_single_frame():
    assert rot.matrix_to_euler_continuous(np.zeros((0, 3, 3)), "XYZ").shape == (0, 3)
    R = rot.euler_to_matrix(np.array([[5.0, 90.0, 7.0]]), "XYZ")
    e = rot.matrix_to_euler_continuous(R, "XYZ")
    assert np.abs(rot.euler_to_matrix(e, "XYZ") - R).max() < 1e-12

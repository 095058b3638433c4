"""trainer/learn/rng.py: the seeded noise of shared/DIFFUSION.md, checked against values computed by a
JavaScript implementation (Math.imul, >>>) of the same definitions."""
import math

import numpy as np

from trainer.learn import rng

# mix32((seed + n * 0x6D2B79F5) mod 2^32), n = 0..15 (uniform = this / 2^32), from node.
MIX = {
    0: [1144304738, 1416247, 958946056, 627933444, 2007157716, 2340967985, 2642484575, 2787370982,
        1958536065, 2496316458, 1057668038, 420269829, 3880206403, 1753221639, 3093645806, 2834277798],
    12345: [4207900869, 1317490944, 2079646450, 3513001552, 2187978186, 1492380277, 316786230, 3291647763,
            4281336957, 3543444592, 1975405240, 4062369846, 3825196835, 4163299428, 2695781441, 1068698135],
}
GAUSS = {
    0: [0.7871846599200555, 0.0016309335012816644, 0.43143961704601397, 0.5649690575787788,
        -1.0777012643800048, -0.3134616047271763, -0.8195174925420556, -1.1129785660739013,
        -0.9628753313457392, -0.5389894968810448, 0.6142399984641469, 0.4337260270330462,
        -1.8123916364558188, 1.1790804088494968, -0.8561082006440874, -1.3472647273850744],
    12345: [-0.9747324511950912, 2.6166681823254323, 0.4763872912803108, -1.047448586662597,
            -0.6860782193681735, 0.9765575386053204, 0.040257386959432914, -0.3893813455492779,
            1.5403719950859276, -3.022094691211901, 1.0463705175588587, -0.3704589371847955,
            2.064877698357825, -0.40272837200761585, 0.010371622204064936, 1.4056283268210377],
}


def mix32_scalar(a: int) -> int:
    """The definition with Python ints, line by line."""
    imul = lambda x, y: (x * y) & 0xFFFFFFFF  # noqa: E731
    a = (a + 0x6D2B79F5) & 0xFFFFFFFF
    t = imul(a ^ (a >> 15), 1 | a)
    t = ((t + imul(t ^ (t >> 7), 61 | t)) & 0xFFFFFFFF) ^ t
    return (t ^ (t >> 14)) & 0xFFFFFFFF


def test_uniform_first_values_match_javascript_bit_for_bit():
    for seed, ints in MIX.items():
        got = rng.uniform(seed, np.arange(16))
        assert [int(v) for v in got * 2**32] == ints
        assert [mix32_scalar((seed + n * 0x6D2B79F5) & 0xFFFFFFFF) for n in range(16)] == ints


def test_gaussian_first_values_match_javascript():
    for seed, vals in GAUSS.items():
        np.testing.assert_allclose(rng.gaussian(seed, 0, 16), vals, rtol=0, atol=1e-12)


def test_vectorised_equals_scalar_definition_far_into_the_stream():
    seed = 987654321
    n = np.array([0, 1, 2**20 + 3, 2**31 + 5, 2**32 - 1, 2**32 + 7])
    got = (rng.uniform(seed, n) * 2**32).astype(np.int64)
    want = [mix32_scalar((seed + int(k % 2**32) * 0x6D2B79F5) & 0xFFFFFFFF) for k in n]
    assert list(got) == want


def test_gaussian_slices_are_consistent_and_pairs_share_a_radius():
    full = rng.gaussian(3, 0, 40)
    np.testing.assert_array_equal(rng.gaussian(3, 13, 10), full[13:23])
    u1 = rng.uniform(3, np.array([10]))[0]
    r = math.sqrt(-2 * math.log(1 - u1))
    assert math.isclose(full[10] ** 2 + full[11] ** 2, r * r, rel_tol=1e-12)


def test_gaussian_statistics():
    g = rng.gaussian(42, 0, 200_000)
    assert abs(g.mean()) < 0.01 and abs(g.std() - 1) < 0.01
    assert abs((g ** 4).mean() - 3) < 0.06  # kurtosis of a normal


def test_sample_seed_and_noise_layout():
    assert rng.sample_seed(12345, 3) == 2179393267  # from node
    assert rng.sample_seed(0, 0) == mix32_scalar(0)
    C, L, k = 3, 5, 2
    s = rng.sample_seed(9, 1)
    n = rng.noise(s, k, C, L)
    assert n.shape == (C, L)
    assert n[2, 4] == rng.gaussian(s, k * C * L + 2 * L + 4, 1)[0]
    # Sample b of a seed is the same however many are drawn.
    b4 = rng.batch_noise(9, k, 4, C, L)
    np.testing.assert_array_equal(b4[1], n)
    np.testing.assert_array_equal(rng.batch_noise(9, k, 2, C, L), b4[:2])
    assert not np.allclose(b4[0], b4[1])

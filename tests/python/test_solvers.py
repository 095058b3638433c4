"""trainer/learn/solvers.py (DPM-Solver++(2M)) against shared/DIFFUSION.md and an exact ODE solution."""
import math

import numpy as np
import pytest

from trainer.learn.diffusion import Diffusion, respaced_timesteps
from trainer.learn.solvers import (dpmpp2m_sample, dpmpp2m_step, half_log_snr, network_calls,
                                   solver_timesteps)


def test_solver_timesteps():
    assert solver_timesteps(1000, 5) == [999, 749, 500, 250, 0]  # 999 (4 - k) / 4, halves up
    for K in (2, 8, 50, 1000):  # from pure noise: DDIM's respaced grid
        assert solver_timesteps(1000, K) == respaced_timesteps(1000, K)[::-1]
    assert solver_timesteps(1000, 8, 950)[0] == 950 and solver_timesteps(1000, 8, 950)[-1] == 0
    assert solver_timesteps(1000, 1) == [999] and solver_timesteps(1000, 2) == [999, 0]
    assert solver_timesteps(1000, 50, 10) == list(range(10, -1, -1))  # at most t_start + 1 calls
    assert solver_timesteps(1000, 3, 0) == [0]
    assert solver_timesteps(7, 7) == [6, 5, 4, 3, 2, 1, 0]
    for T, K, t0 in [(1000, 50, None), (1000, 1000, None), (20, 15, None), (1000, 30, 40)]:
        ts = solver_timesteps(T, K, t0)
        assert len(ts) == min(K, (T - 1 if t0 is None else t0) + 1)
        assert all(a > b for a, b in zip(ts, ts[1:])) and ts[-1] == 0
    for bad in [(1000, 0, None), (1000, 1001, None), (1000, 5, 1000), (1000, 5, -1)]:
        with pytest.raises(ValueError):
            solver_timesteps(*bad)


def test_network_calls():
    assert network_calls("dpmpp2m", 1000, 8) == 8 and network_calls("dpmpp2m", 1000, 8, 950) == 8
    assert network_calls("ddim", 1000, 50) == 50 and network_calls("ddim", 1000, 50, 950) == 48
    with pytest.raises(ValueError):
        network_calls("euler", 1000, 8)


def test_half_log_snr_falls_with_t():
    d = Diffusion()
    lam = [half_log_snr(d, t) for t in range(d.T)]
    assert all(a > b for a, b in zip(lam, lam[1:]))
    ab = d.alphas_cumprod[500]
    assert lam[500] == pytest.approx(math.log(math.sqrt(ab) / math.sqrt(1 - ab)), rel=1e-12)


def test_the_first_step_is_ddims_and_the_second_order_uses_the_previous_x0():
    d = Diffusion()
    g = np.random.default_rng(0)
    x, x0, prev = (g.standard_normal((2, 3, 5)) for _ in range(3))
    fixed = lambda a: lambda xx, t: a.astype(np.float32)  # noqa: E731
    want, _ = d.ddim_step(fixed(x0), x, 700, 500, 0.0, None)
    x0_32 = x0.astype(np.float32).astype(np.float64)
    np.testing.assert_allclose(dpmpp2m_step(d, x, x0_32, None, None, 700, 500), want, rtol=1e-12)
    # D = x0 + (x0 - prev) / (2 r): with prev = x0 the second order step is the first order one
    np.testing.assert_allclose(dpmpp2m_step(d, x, x0_32, x0_32, 900, 700, 500), want, rtol=1e-12)
    assert not np.allclose(dpmpp2m_step(d, x, x0_32, prev, 900, 700, 500), want)


def test_two_calls_are_ddim_and_a_perfect_denoiser_gives_the_clean_motion():
    d = Diffusion()
    g = np.random.default_rng(1)
    x0 = g.standard_normal((2, 3, 7)).astype(np.float32).astype(np.float64)
    xT = g.standard_normal((2, 3, 7))
    net = lambda x, t: (0.3 * x + 0.1 * t[:, None, None] / 1000).astype(np.float32)  # noqa: E731
    np.testing.assert_array_equal(dpmpp2m_sample(d, net, lambda k: xT, 2), d.ddim_sample(net, lambda k: xT, steps=2))
    oracle = lambda x, t: np.broadcast_to(x0, x.shape).astype(np.float32)  # noqa: E731
    np.testing.assert_array_equal(dpmpp2m_sample(d, oracle, lambda k: xT, 8), x0)


def _gaussian(d: Diffusion, var: float):
    """The exact x0 of data ~ N(0, var) elementwise, and the exact end of the probability-flow ODE
    from x at step t: x sqrt(var) / sqrt(ab var + 1 - ab)."""
    def net(x, t):
        ab = d.alphas_cumprod[int(t[0])]
        return (math.sqrt(ab) * var / (ab * var + 1 - ab) * x.astype(np.float64)).astype(np.float32)

    def exact(x, t):
        ab = d.alphas_cumprod[t]
        return x * math.sqrt(var) / math.sqrt(ab * var + 1 - ab)
    return net, exact


@pytest.mark.parametrize("t_start", [None, 950])
def test_on_gaussian_data_it_is_closer_to_the_ode_than_ddim_with_as_many_calls(t_start):
    d = Diffusion()
    net, exact = _gaussian(d, 0.25)
    x = np.random.default_rng(2).standard_normal((1, 4, 400))
    want = exact(x, 999 if t_start is None else t_start)
    kw = {} if t_start is None else {"x_start": x, "t_start": t_start}
    errors = []
    for calls, factor in ((6, 1.2), (10, 2.0), (20, 10.0)):  # measured: 1.3-1.4, 2.6-3.0, 24-75
        err = np.abs(dpmpp2m_sample(d, net, lambda k: x, calls, **kw) - want).max()
        err_ddim = np.abs(d.ddim_sample(net, lambda k: x, steps=calls, **kw) - want).max()
        assert err * factor < err_ddim, (calls, err, err_ddim)
        errors.append(err)
    assert errors[0] > errors[1] > errors[2]  # it converges to the ODE's solution


def test_deterministic_and_one_call_per_timestep_from_an_sdedit_start():
    d = Diffusion()
    seen = []
    def net(x, t):
        assert x.dtype == np.float32 and t.dtype == np.float32
        seen.append(int(t[0]))
        return np.tanh(x)
    x = np.random.default_rng(3).standard_normal((2, 2, 9))
    a = dpmpp2m_sample(d, net, lambda k: x, 6, x_start=x, t_start=950)
    assert seen == solver_timesteps(1000, 6, 950) and seen[0] == 950
    b = dpmpp2m_sample(d, net, lambda k: x, 6, x_start=x, t_start=950)
    np.testing.assert_array_equal(a, b)

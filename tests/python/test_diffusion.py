"""trainer/learn/diffusion.py against the definitions of shared/DIFFUSION.md."""
import math

import numpy as np
import pytest
import torch

from trainer.learn.diffusion import Diffusion, respaced_timesteps


def test_cosine_schedule_matches_the_formula():
    d = Diffusion("cosine", 1000)
    f = lambda u: math.cos((u + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    for i in (0, 1, 500, 998, 999):
        assert d.betas[i] == pytest.approx(min(1 - f((i + 1) / 1000) / f(i / 1000), 0.999), rel=1e-12)
    assert d.betas[-1] == 0.999  # clipped
    assert np.all(np.diff(d.alphas_cumprod) < 0) and d.alphas_cumprod[-1] < 1e-8
    # alphas_cumprod follows f(t / T) / f(0) where no beta is clipped
    assert d.alphas_cumprod[499] == pytest.approx(f(500 / 1000) / f(0), rel=1e-9)
    assert d.betas.dtype == np.float64


def test_linear_schedule_and_describe():
    d = Diffusion("linear", 1000)
    assert d.betas[0] == pytest.approx(1e-4) and d.betas[-1] == pytest.approx(0.02)
    assert d.describe() == {"schedule": "linear", "timesteps": 1000, "prediction": "x0",
                            "beta_start": pytest.approx(1e-4), "beta_end": pytest.approx(0.02)}
    c = Diffusion().describe()
    assert c == {"schedule": "cosine", "timesteps": 1000, "prediction": "x0", "cosine_s": 0.008, "max_beta": 0.999}
    assert Diffusion.from_json(c).alphas_cumprod.tolist() == Diffusion().alphas_cumprod.tolist()
    with pytest.raises(ValueError):
        Diffusion("quadratic")


def test_posterior_arrays():
    d = Diffusion()
    b, ac, acp = d.betas, d.alphas_cumprod, d.alphas_cumprod_prev
    assert acp[0] == 1.0 and np.array_equal(acp[1:], ac[:-1])
    np.testing.assert_allclose(d.posterior_variance, b * (1 - acp) / (1 - ac), rtol=1e-14)
    assert d.posterior_variance[0] == 0.0
    assert d.posterior_log_variance_clipped[0] == d.posterior_log_variance_clipped[1] == math.log(d.posterior_variance[1])
    np.testing.assert_allclose(d.posterior_mean_coef1, b * np.sqrt(acp) / (1 - ac), rtol=1e-14)
    np.testing.assert_allclose(d.posterior_mean_coef2, (1 - acp) * np.sqrt(1 - b) / (1 - ac), rtol=1e-14)
    # the posterior mean of x0 itself at t = 0 is x0: coef1 = 1, coef2 = 0
    assert d.posterior_mean_coef1[0] == pytest.approx(1.0) and d.posterior_mean_coef2[0] == 0.0


def test_respaced_timesteps():
    assert respaced_timesteps(1000, 5) == [0, 250, 500, 749, 999]
    assert respaced_timesteps(1000, 1) == [999]
    assert respaced_timesteps(1000, 1000) == list(range(1000))
    assert respaced_timesteps(11, 3) == [0, 5, 10]
    assert respaced_timesteps(8, 3) == [0, 4, 7]  # 3.5 rounds up (half away from zero), as Math.round
    with pytest.raises(ValueError):
        respaced_timesteps(1000, 0)


def test_q_sample_numpy_and_torch_agree_and_have_the_right_variance():
    d = Diffusion()
    rng = np.random.default_rng(0)
    x0 = rng.standard_normal((3, 4, 5))
    noise = rng.standard_normal((3, 4, 5))
    t = np.array([0, 500, 999])
    a = d.q_sample(x0, t, noise)
    b = d.q_sample(torch.tensor(x0), torch.tensor(t), torch.tensor(noise)).numpy()
    np.testing.assert_allclose(a, b, rtol=1e-12)
    np.testing.assert_allclose(a[1], math.sqrt(d.alphas_cumprod[500]) * x0[1] + math.sqrt(1 - d.alphas_cumprod[500]) * noise[1])
    big = d.q_sample(np.zeros((1, 1, 100_000)), np.array([300]), rng.standard_normal((1, 1, 100_000)))
    assert big.var() == pytest.approx(1 - d.alphas_cumprod[300], rel=0.02)


def _oracle(x0):
    return lambda x, t: np.broadcast_to(x0, x.shape).astype(np.float32)


def test_samplers_return_the_clean_motion_for_a_perfect_denoiser():
    d = Diffusion()
    x0 = np.random.default_rng(1).standard_normal((2, 3, 7)).astype(np.float32).astype(np.float64)
    gen = np.random.default_rng(2)
    noise_fn = lambda k: gen.standard_normal((2, 3, 7))  # noqa: E731
    np.testing.assert_array_equal(d.ddim_sample(_oracle(x0), noise_fn, steps=10), x0)
    np.testing.assert_allclose(d.ddim_sample(_oracle(x0), noise_fn, steps=7, eta=1.0), x0, atol=1e-12)
    np.testing.assert_allclose(d.p_sample_loop(_oracle(x0), noise_fn), x0, atol=1e-12)


def test_ddim_with_eta_1_on_consecutive_steps_is_the_ancestral_step():
    d = Diffusion()
    rng = np.random.default_rng(3)
    x_t, noise, fixed = (rng.standard_normal((1, 2, 5)) for _ in range(3))
    net = _oracle(fixed)
    for t in (1, 2, 40, 999):
        a, _ = d.p_sample(net, x_t, t, noise)
        b, _ = d.ddim_step(net, x_t, t, t - 1, 1.0, noise)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_ddim_uses_the_draws_in_order_and_calls_the_net_with_float32_steps():
    d = Diffusion()
    calls, draws = [], []
    def net(x, t):
        assert x.dtype == np.float32 and t.dtype == np.float32 and t.shape == (x.shape[0],)
        calls.append(float(t[0]))
        return np.zeros_like(x)
    def noise_fn(k):
        draws.append(k)
        return np.ones((2, 1, 3))
    d.ddim_sample(net, noise_fn, steps=5, eta=0.5)
    assert calls == [999, 749, 500, 250, 0]
    assert draws == [0, 1, 2, 3, 4, 5]
    calls.clear()
    d.ddim_sample(net, noise_fn, steps=5, x_start=np.zeros((2, 1, 3)), t_start=600)
    assert calls == [600, 500, 250, 0]

"""DPM-Solver++(2M): the few-step sampler of shared/DIFFUSION.md "DPM-Solver++(2M)", numpy float64.

The network predicts x0, so the probability-flow ODE is solved in its data-prediction form (Lu et
al. 2022, "DPM-Solver++", multistep second order) on the schedule's half log-SNR
lambda_t = log(alpha_t / sigma_t), alpha_t = sqrt(alphas_cumprod[t]), sigma_t = sqrt(1 - alphas_cumprod[t]).
With only first-order updates it is exactly DDIM with eta = 0 on the same timesteps; the second
order reuses the previous call's x0, so it costs no extra network call.

Every visited timestep is one network call (batch B): `steps` = network calls, also from an
SDEdit start, where the grid runs from t_start down to 0 instead of the respaced DDIM grid cut at
t_start. The same names as web/src/core/solver.ts. Deterministic: the only noise is draw 0.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .diffusion import Diffusion, Net, NoiseFn

SAMPLERS = ("ddim", "dpmpp2m", "distilled")  # manifest sampling.sampler and --sampler; ddim is the reference,
# distilled is DDIM (eta 0) with the model's few-step student network (trainer/learn/distill.py)


def half_log_snr(diff: Diffusion, t: int) -> float:
    """lambda_t = log(alpha_t / sigma_t) = 0.5 log(ab / (1 - ab)); falls as t rises."""
    ab = diff.alphas_cumprod[t]
    return 0.5 * (math.log(ab) - math.log1p(-ab))


def solver_timesteps(T: int, steps: int, t_start: int | None = None) -> list[int]:
    """The timesteps DPM-Solver++(2M) visits, highest first: K = min(steps, t_start + 1) whole
    numbers spread evenly from t_start (default T - 1) down to 0,
    t_k = floor(t_start (K - 1 - k) / (K - 1) + 0.5) for k = 0..K-1 (K = 1: [t_start])."""
    top = T - 1 if t_start is None else int(t_start)
    if not 0 <= top <= T - 1:
        raise ValueError(f"t_start: is {top}, expected a whole number from 0 to {T - 1}")
    if not (isinstance(steps, (int, np.integer)) and 1 <= steps <= T):
        raise ValueError(f"steps: is {steps}, expected a whole number from 1 to T = {T}")
    K = min(int(steps), top + 1)
    if K == 1:
        return [top]
    return [int(math.floor(top * (K - 1 - k) / (K - 1) + 0.5)) for k in range(K)]


def dpmpp2m_step(diff: Diffusion, x: np.ndarray, x0: np.ndarray, prev_x0: np.ndarray | None,
                 t_before: int | None, t: int, t_next: int) -> np.ndarray:
    """One DPM-Solver++(2M) step from t to t_next < t given the net's x0 (B, C, L) at t, and the
    x0 of the call before at t_before > t (None on the first step: then it is DDIM's step):
    x' = (sigma' / sigma) x - alpha' expm1(-h) D, h = lambda(t_next) - lambda(t), with D = x0, or
    D = (1 + 1 / (2 r)) x0 - prev_x0 / (2 r), r = (lambda(t) - lambda(t_before)) / h."""
    lam, lam_next = half_log_snr(diff, t), half_log_snr(diff, t_next)
    h = lam_next - lam
    if prev_x0 is None:
        d = x0
    else:
        r = (lam - half_log_snr(diff, t_before)) / h
        d = (1.0 + 0.5 / r) * x0 - (0.5 / r) * prev_x0
    ab, ab_next = diff.alphas_cumprod[t], diff.alphas_cumprod[t_next]
    return math.sqrt((1.0 - ab_next) / (1.0 - ab)) * x - math.sqrt(ab_next) * math.expm1(-h) * d


def dpmpp2m_loop(diff: Diffusion, net: Net, x: np.ndarray, ts: list[int],
                 callback: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                 inpaint=None) -> np.ndarray:
    """Solve from x (B, C, L) at ts[0] through every entry of ts (strictly decreasing), one network
    call per entry: dpmpp2m_step after each call but the last, whose x0 is returned. The first
    step and the step into the last timestep are first order: the last interval runs to
    lambda(0), so its h is large against the one before, where the second order's extrapolation
    by 1 / (2 r) would amplify the error (DPM-Solver++'s "lower order final").
    callback(k, x_next, x0) after call k = 1..K (after the last, x_next is that x0). inpaint: an
    Inpaint (trainer/learn/inpaint.py) applied to every call's x0, so D and the previous x0 are
    the replaced ones and the returned motion holds the fixed values exactly."""
    prev_x0 = None
    for j, t in enumerate(ts):
        x0 = diff._net(net, x, t, inpaint)
        if j == len(ts) - 1:
            if callback:
                callback(j + 1, x0, x0)
            return x0
        last = j == len(ts) - 2  # the step into the last timestep is first order (DDIM's), see above
        x = dpmpp2m_step(diff, x, x0, None if last else prev_x0, ts[j - 1] if j else None, t, ts[j + 1])
        prev_x0 = x0
        if callback:
            callback(j + 1, x, x0)
    raise ValueError("dpmpp2m_loop: ts is empty")


def dpmpp2m_sample(diff: Diffusion, net: Net, noise_fn: NoiseFn, steps: int = 10,
                   x_start: np.ndarray | None = None, t_start: int | None = None,
                   callback: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                   inpaint=None) -> np.ndarray:
    """DPM-Solver++(2M) over solver_timesteps(T, steps, t_start): from noise_fn(0) at T - 1, or
    from x_start (B, C, L, already noised to t_start: SDEdit). inpaint: see dpmpp2m_loop.
    Returns the clean motion (B, C, L)."""
    ts = solver_timesteps(diff.T, steps, t_start)
    x = noise_fn(0) if x_start is None else x_start
    return dpmpp2m_loop(diff, net, np.asarray(x, dtype=np.float64), ts, callback, inpaint)


def network_calls(sampler: str, T: int, steps: int, t_start: int | None = None) -> int:
    """How many network calls one sampling run makes: DDIM visits t_start and the respaced steps
    below it (so does the distilled student's DDIM); DPM-Solver++(2M) visits min(steps, t_start + 1) timesteps."""
    from .diffusion import respaced_timesteps

    if sampler == "dpmpp2m":
        return len(solver_timesteps(T, steps, t_start))
    if sampler in ("ddim", "distilled"):
        ts = respaced_timesteps(T, steps)
        return steps if t_start is None else 1 + sum(1 for t in ts if t < t_start)
    raise ValueError(f"sampler: is {sampler!r}, expected one of {', '.join(SAMPLERS)}")

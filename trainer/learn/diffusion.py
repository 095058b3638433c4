"""The diffusion schedule and samplers of shared/DIFFUSION.md, as float64 numpy (no torch).

OpenAI improved-diffusion style: `Diffusion` holds the schedule arrays and takes the network as
an argument, `net(x (B, C, L) float32, t (B,) float32) -> x0 (B, C, L)`. The sampler state is
float64; the net sees it cast to float32. t = 0 is the least noisy step, T - 1 the noisiest.
q_sample also accepts torch tensors (training), imported lazily so that sampling never needs torch.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

Net = Callable[[np.ndarray, np.ndarray], np.ndarray]
NoiseFn = Callable[[int], np.ndarray]  # draw index k -> (B, C, L) standard normal


def cosine_betas(T: int, s: float = 0.008, max_beta: float = 0.999) -> np.ndarray:
    f = lambda u: np.cos((u + s) / (1 + s) * math.pi / 2) ** 2  # noqa: E731
    i = np.arange(T, dtype=np.float64)
    return np.minimum(1.0 - f((i + 1) / T) / f(i / T), max_beta)


def linear_betas(T: int) -> np.ndarray:
    return np.linspace(0.1 / T, 20.0 / T, T, dtype=np.float64)


def respaced_timesteps(T: int, K: int) -> list[int]:
    """The K steps DDIM visits (from the last entry to the first): round(k (T-1) / (K-1))."""
    if not 1 <= K <= T:  # more than T would visit steps twice; the web refuses them too
        raise ValueError(f"steps: is {K}, expected a whole number from 1 to T = {T}")
    if K == 1:
        return [T - 1]
    # Python's round() is half-to-even; the spec means half away from zero (Math.round for >= 0).
    return [int(math.floor(k * (T - 1) / (K - 1) + 0.5)) for k in range(K)]


class Diffusion:
    """Schedule arrays (T,) float64: betas, alphas, alphas_cumprod, alphas_cumprod_prev,
    posterior_variance, posterior_log_variance_clipped, posterior_mean_coef1/2."""

    def __init__(self, schedule: str = "cosine", timesteps: int = 1000, cosine_s: float = 0.008,
                 max_beta: float = 0.999):
        self.schedule, self.T = schedule, int(timesteps)
        self.cosine_s, self.max_beta = cosine_s, max_beta
        if schedule == "cosine":
            b = cosine_betas(self.T, cosine_s, max_beta)
        elif schedule == "linear":
            b = linear_betas(self.T)
        else:
            raise ValueError(f"schedule must be cosine or linear, got {schedule!r}")
        self.betas = b
        self.alphas = 1.0 - b
        self.alphas_cumprod = np.cumprod(self.alphas)
        self.alphas_cumprod_prev = np.concatenate([[1.0], self.alphas_cumprod[:-1]])
        ac, acp = self.alphas_cumprod, self.alphas_cumprod_prev
        self.posterior_variance = b * (1.0 - acp) / (1.0 - ac)
        pv = self.posterior_variance
        self.posterior_log_variance_clipped = np.log(np.concatenate([pv[1:2], pv[1:]])) if self.T > 1 else np.log(pv)
        self.posterior_mean_coef1 = b * np.sqrt(acp) / (1.0 - ac)
        self.posterior_mean_coef2 = (1.0 - acp) * np.sqrt(self.alphas) / (1.0 - ac)

    @staticmethod
    def from_json(d: dict) -> "Diffusion":
        """From manifest["diffusion"] (describe()'s output)."""
        return Diffusion(d["schedule"], d["timesteps"], d.get("cosine_s", 0.008), d.get("max_beta", 0.999))

    def describe(self) -> dict:
        """The manifest's "diffusion" section."""
        d = {"schedule": self.schedule, "timesteps": self.T, "prediction": "x0"}
        if self.schedule == "cosine":
            d.update(cosine_s=self.cosine_s, max_beta=self.max_beta)
        else:
            d.update(beta_start=float(self.betas[0]), beta_end=float(self.betas[-1]))
        return d

    # --- forward process ---
    def q_sample(self, x0, t, noise):
        """sqrt(ab_t) x0 + sqrt(1 - ab_t) noise; x0, noise (B, C, L) numpy or torch, t (B,) ints."""
        a, s = np.sqrt(self.alphas_cumprod), np.sqrt(1.0 - self.alphas_cumprod)
        if type(x0).__module__.startswith("torch"):
            import torch

            a_t = torch.as_tensor(a, dtype=x0.dtype, device=x0.device)[t].view(-1, 1, 1)
            s_t = torch.as_tensor(s, dtype=x0.dtype, device=x0.device)[t].view(-1, 1, 1)
            return a_t * x0 + s_t * noise
        t = np.asarray(t, dtype=np.int64)
        return a[t][:, None, None] * x0 + s[t][:, None, None] * noise

    # --- one step each ---
    def _net(self, net: Net, x: np.ndarray, t: int, inpaint=None) -> np.ndarray:
        """x0 = net(x, t) as float64; with `inpaint` (trainer/learn/inpaint.py) its fixed values
        replace the prediction on the mask, the step then uses that x0."""
        tt = np.full((x.shape[0],), t, dtype=np.float32)
        x0 = np.asarray(net(x.astype(np.float32), tt), dtype=np.float64)
        return x0 if inpaint is None else inpaint.apply(x0)

    def p_sample(self, net: Net, x_t: np.ndarray, t: int, noise: np.ndarray | None,
                 inpaint=None) -> tuple[np.ndarray, np.ndarray]:
        """Ancestral posterior step t -> t-1 (Algorithm 1). Returns (x_{t-1}, x0); inpaint: see _net."""
        x0 = self._net(net, x_t, t, inpaint)
        mean = self.posterior_mean_coef1[t] * x0 + self.posterior_mean_coef2[t] * x_t
        if t > 0:
            mean = mean + math.exp(0.5 * self.posterior_log_variance_clipped[t]) * noise
        return mean, x0

    def ddim_step(self, net: Net, x_t: np.ndarray, t: int, t_prev: int | None, eta: float,
                  noise: np.ndarray | None, inpaint=None) -> tuple[np.ndarray, np.ndarray]:
        """Respaced step t -> t_prev (None: to the clean motion). Returns (x_prev, x0); inpaint: see _net."""
        x0 = self._net(net, x_t, t, inpaint)
        ab = self.alphas_cumprod[t]
        ab_prev = 1.0 if t_prev is None else self.alphas_cumprod[t_prev]
        eps = (x_t - math.sqrt(ab) * x0) / math.sqrt(1.0 - ab)
        sigma = eta * math.sqrt((1.0 - ab_prev) / (1.0 - ab)) * math.sqrt(1.0 - ab / ab_prev)
        x_prev = math.sqrt(ab_prev) * x0 + math.sqrt(max(1.0 - ab_prev - sigma * sigma, 0.0)) * eps
        if sigma > 0:
            x_prev = x_prev + sigma * noise
        return x_prev, x0

    # --- loops ---
    def p_sample_loop(self, net: Net, noise_fn: NoiseFn, progress: bool = False,
                      callback: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                      inpaint=None) -> np.ndarray:
        """Full ancestral sampling over all T steps. noise_fn(0) is x_T, noise_fn(k) the noise of
        the k-th step taken. callback(k, x_next, x0) after step k = 1..T. inpaint: an Inpaint
        (trainer/learn/inpaint.py) applied to every step's x0. Returns (B, C, L)."""
        x = noise_fn(0)
        for k, t in enumerate(_progress(range(self.T - 1, -1, -1), progress, "ancestral"), start=1):
            x, x0 = self.p_sample(net, x, t, noise_fn(k) if t > 0 else None, inpaint)
            if callback:
                callback(k, x, x0)
        return x

    def ddim_sample(self, net: Net, noise_fn: NoiseFn, steps: int = 50, eta: float = 0.0,
                    progress: bool = False, x_start: np.ndarray | None = None, t_start: int | None = None,
                    callback: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                    inpaint=None) -> np.ndarray:
        """Respaced DDIM over `steps` steps. x_start/t_start: SDEdit, begin at step t_start from
        x_start (already noised) and visit t_start then the respaced steps below it. inpaint: an
        Inpaint (trainer/learn/inpaint.py) applied to every step's x0. Returns (B, C, L)."""
        ts = respaced_timesteps(self.T, steps)[::-1]
        if t_start is not None:
            ts = [t_start] + [t for t in ts if t < t_start]
        x = noise_fn(0) if x_start is None else x_start
        for k, t in enumerate(_progress(ts, progress, "ddim"), start=1):
            t_prev = ts[k] if k < len(ts) else None
            x, x0 = self.ddim_step(net, x, t, t_prev, eta, noise_fn(k) if eta > 0 else None, inpaint)
            if callback:
                callback(k, x, x0)
        return x


def _progress(it, on: bool, desc: str):
    if not on:
        return it
    from tqdm import tqdm

    return tqdm(it, desc=desc, unit="step", leave=False)

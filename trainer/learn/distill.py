"""A few-step student: the trained network distilled so that K plain DDIM steps land where the
teacher's K x substeps DDIM steps land (progressive distillation, Salimans and Ho 2022, done in
one round with a many-step teacher). The command is trainer.learn.distill_model.

Why: the crowd and the single view pay one network call per step per agent, and DPM-Solver++(2M)
needs 15 calls on the bundled spider to keep 50-step DDIM's quality (issue 16, docs/steps.md);
fewer calls of the same network lose coverage (0.83 at 4 calls against 0.94). A student trained
for a fixed grid of K steps learns to jump a whole interval of that grid in one call.

The student has the teacher's architecture and starts from its weights; it is exported as a
second ONNX file of the model folder (student.onnx, the same inputs and outputs), and sampled with
respaced DDIM (eta 0) over K steps, shared/DIFFUSION.md "Distilled student".

The grid: the steps the student's DDIM visits at the model's default variety (visits: the SDEdit
start t0 and the respaced entries of respaced_timesteps(T, K) below it; from pure noise all K).
Target: for a grid step t -> s (s the next lower entry; none after entry 0), the teacher runs
`substeps` DDIM steps from x_t to x_s at the evenly spaced steps between them; the student's x0
is the one whose single DDIM step gives that x_s:
    c = sqrt((1 - ab_s) / (1 - ab_t)),   x0* = (x_s - c x_t) / (sqrt(ab_s) - c sqrt(ab_t)),
and at t = 0 (no s) the teacher's own x0. x_t = q_sample(crop, t, noise) of random crops of the
normalized clip (clip.f32). A share OFF_GRID of the batch is drawn at any step, stepping to the
entry below it: the first step from another variety's start is one of those. The loss is the
mean squared error on x0*.

Measured (docs/quality.md "Few network calls: a distilled student"): on the bundled spider (8
steps, 6 minutes) a student trained on the 8 entries of the plain grid came out 5-7 % above 50-step
DDIM's global diversity on the calibration's seeds (the tolerance is 5 %); trained on the visits of
its default variety's start (t0 = 950), 3-5 %. On the four evaluation clips' models the student
kept coverage and smoothness but its global diversity stayed 0-12 % above the reference's, so it
was not adopted there. Tried and not kept: the x0 error weighted by
min(1 / (1 - ab_t), 20) (no change on the spider), inputs taken from the teacher's own sampling path
for half the steps instead of noised crops (the chicken's worst seed 11.8 -> 7.6 %, still outside).
"""
from __future__ import annotations

import copy
import math
import time

import numpy as np

from .diffusion import Diffusion, respaced_timesteps

STEPS = 0  # the student's DDIM steps (its network calls from noise); 0 = auto_steps of the calibrated calls
MIN_STEPS = 4  # the fewest auto_steps gives
SUBSTEPS = 0  # teacher DDIM steps per student step; 0 = auto_substeps
TEACHER_STEPS = 48  # auto_substeps: the teacher's steps in all, about the 50-step reference
OFF_GRID = 0.25  # share of each batch drawn between grid entries
BATCH = 16  # crops per step
LR = 3e-4  # AdamW, cosine decay to LR * LR_FINAL over the budget
LR_FINAL = 0.1
EMA = 0.99  # moving average of the student's weights, the one exported
MINUTES = 6.0  # wall-clock budget of a distillation


def auto_steps(calls: int) -> int:
    """The student's steps for a model whose calibrated sampler makes `calls` network calls: half
    of them (one round of progressive distillation halves the steps), at least MIN_STEPS."""
    return max(MIN_STEPS, math.ceil(calls / 2))


def auto_substeps(steps: int) -> int:
    """Teacher DDIM steps per student step, so that the teacher makes about TEACHER_STEPS in all."""
    return max(1, round(TEACHER_STEPS / steps))


def visits(T: int, steps: int, t_start: int | None = None) -> np.ndarray:
    """The steps the student's DDIM visits, ascending: respaced_timesteps(T, steps), from an
    SDEdit start t_start that entry and the respaced ones below it (Diffusion.ddim_sample)."""
    grid = respaced_timesteps(T, steps)
    return np.asarray(grid if t_start is None else [t for t in grid if t < t_start] + [t_start])


def grid_targets(grid: np.ndarray, t: np.ndarray) -> np.ndarray:
    """For steps t (B,) ints: the entry of `grid` (ascending visits) each one steps to, -1 for none
    (t = grid[0] = 0); a t between entries steps to the entry below it."""
    below = np.searchsorted(grid, t, side="left") - 1  # the largest entry < t
    return np.where(below >= 0, grid[np.maximum(below, 0)], -1)


def draw_steps(grid: np.ndarray, T: int, n: int, rng: np.random.Generator, off_grid: float = OFF_GRID) -> np.ndarray:
    """(n,) int64 steps: entries of `grid` (every one as often) and, for a share off_grid, any step."""
    t = grid[rng.integers(0, len(grid), n)]
    anywhere = rng.random(n) < off_grid
    t[anywhere] = rng.integers(1, T, int(anywhere.sum()))
    return t.astype(np.int64)


def teacher_targets(diff: Diffusion, teacher, x_t, t: np.ndarray, s: np.ndarray, substeps: int):
    """x0* (B, C, L) torch float32: the student's x0 that makes one DDIM step t -> s equal the
    teacher's `substeps` DDIM steps (s = -1: the teacher's x0 at t). teacher: a torch net(x, t) -> x0."""
    import torch

    ab = torch.as_tensor(diff.alphas_cumprod, dtype=torch.float64)
    final = torch.as_tensor(s < 0).view(-1, 1, 1)
    end = np.maximum(s, 0)
    x, first_x0 = x_t.double(), None
    for j in range(substeps):
        u = np.round(t - j * (t - end) / substeps).astype(np.int64)
        u_next = np.round(t - (j + 1) * (t - end) / substeps).astype(np.int64)
        x0 = teacher(x.float(), torch.as_tensor(u, dtype=torch.float32)).double()
        first_x0 = x0 if first_x0 is None else first_x0
        a, a_n = ab[u].view(-1, 1, 1), ab[u_next].view(-1, 1, 1)
        eps = (x - a.sqrt() * x0) / (1 - a).sqrt()
        x = a_n.sqrt() * x0 + (1 - a_n).sqrt() * eps  # u_next = u (a t = 0 sample) leaves x as it is
    a_t, a_s = ab[t].view(-1, 1, 1), ab[end].view(-1, 1, 1)
    c = ((1 - a_s) / (1 - a_t)).sqrt()
    denom = torch.where(final, torch.ones_like(a_t), a_s.sqrt() - c * a_t.sqrt())
    target = torch.where(final, first_x0, (x - c * x_t.double()) / denom)
    return target.float()


class Distiller:
    """Student, its EMA, optimiser and crop generator for one distillation of `teacher` (a torch
    Denoiser) on the normalized clip z (C, F) float32; step() is one update."""

    def __init__(self, teacher, diff: Diffusion, z: np.ndarray, crop: int, steps: int = 8,
                 substeps: int = 6, seed: int = 0, batch: int = BATCH, lr: float = LR,
                 t_start: int | None = None):
        import torch

        torch.manual_seed(seed)
        self.teacher = teacher.eval().requires_grad_(False)
        self.student = copy.deepcopy(teacher).requires_grad_(True)
        for block in self.student.blocks:  # the targets are deterministic: no stochastic depth
            block.drop_path = 0.0
        self.ema = copy.deepcopy(self.student).requires_grad_(False).eval()
        self.params, self.ema_params = list(self.student.parameters()), list(self.ema.parameters())
        self.opt = torch.optim.AdamW(self.params, lr=lr, weight_decay=0.0)
        self.diff, self.substeps, self.batch, self.lr = diff, substeps, batch, lr
        self.grid = visits(diff.T, steps, t_start)  # the steps sampling visits (from the default variety's start)
        self.data = torch.as_tensor(np.ascontiguousarray(z, dtype=np.float32))
        self.L = min(int(crop), self.data.shape[1])
        self.rng = np.random.default_rng(seed)
        self.gen = torch.Generator().manual_seed(seed)
        self.step_count, self.losses = 0, []

    def crops(self):
        import torch

        F = self.data.shape[1]
        starts = self.rng.integers(0, F - self.L + 1, self.batch)
        idx = torch.as_tensor(starts[:, None] + np.arange(self.L)[None])
        return self.data[:, idx].permute(1, 0, 2)

    def noised_pairs(self):
        """(x_t, t, target) for a batch of crops noised to drawn steps (draw_steps)."""
        import torch

        x0 = self.crops()
        t = draw_steps(self.grid, self.diff.T, self.batch, self.rng)
        s = grid_targets(self.grid, t)
        x_t = self.diff.q_sample(x0, t, torch.randn(x0.shape, generator=self.gen)).float()
        with torch.no_grad():
            return x_t, t, teacher_targets(self.diff, self.teacher, x_t, t, s, self.substeps)

    def step(self, progress: float) -> float:
        import torch

        x_t, t, target = self.noised_pairs()
        lr = self.lr * (LR_FINAL + (1 - LR_FINAL) * 0.5 * (1 + math.cos(math.pi * min(max(progress, 0.0), 1.0))))
        for g in self.opt.param_groups:
            g["lr"] = lr
        self.student.train()
        loss = torch.nn.functional.mse_loss(self.student(x_t, torch.as_tensor(t, dtype=torch.float32)), target)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.params, 1.0, foreach=True)
        self.opt.step()
        self.step_count += 1
        d = min(EMA, (1 + self.step_count) / (10 + self.step_count))
        with torch.no_grad():
            torch._foreach_lerp_(self.ema_params, self.params, 1 - d)
        self.losses.append(float(loss.detach()))
        return self.losses[-1]

    def fit(self, minutes: float = MINUTES, max_steps: int = 0, progress: bool = True) -> None:
        """Train for `minutes` of wall time (or max_steps steps when given)."""
        from .progress import Progress

        budget = minutes * 60.0
        total = max_steps if max_steps else int(round(budget))
        bar = Progress(total, unit="step" if max_steps else "s", enabled=progress, desc="distill")
        t0 = time.monotonic()
        try:
            while True:
                elapsed = time.monotonic() - t0
                frac = self.step_count / max_steps if max_steps else elapsed / max(1e-9, budget)
                if frac >= 1:
                    break
                loss = self.step(frac)
                if self.step_count % 10 == 0:
                    bar.update(self.step_count if max_steps else min(total, int(elapsed)),
                               f"step {self.step_count}, loss {loss:.5f}")
        finally:
            bar.close()

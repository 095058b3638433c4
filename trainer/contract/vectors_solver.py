"""Golden vectors of DPM-Solver++(2M) (trainer/learn/solvers.py) for the web side: shared/vectors/solver.json.

Written by trainer.contract.vectors_sampler.write with its tiny model: half log-SNR values, the
solver's timesteps for several (T, steps, t_start), and two whole runs of the tiny net, seed 7,
B = 2, 16 frames, 5 calls: from pure noise (with the first 3 calls' x0 and next state) and from
its clip noised to the step of variety 0.5 (SDEdit); and the distilled sampler's run from that start
(DDIM with eta 0, the tiny net standing in for a student). Numbers rounded to 7 significant digits, as
sampler.json's; the web side checks them within 1e-4.
"""
from __future__ import annotations

import numpy as np

from ..learn import rng
from ..learn.diffusion import Diffusion, respaced_timesteps
from ..learn.sdedit import start_windows, variety_step
from ..learn.solvers import dpmpp2m_sample, half_log_snr, solver_timesteps

CHECK_T = [0, 1, 2, 10, 100, 500, 950, 998, 999]
GRIDS = [(1000, 5, None), (1000, 8, None), (1000, 50, None), (1000, 8, 950), (1000, 50, 10), (1000, 1, None),
         (1000, 2, None), (1000, 3, 0), (20, 15, None), (7, 7, None)]


def solver_vectors(diff: Diffusion, ref, clip: np.ndarray, C: int, seed: int, batch: int, frames: int, steps: int,
                   rounded) -> dict:
    """The document of solver.json; ref: the float64 reference net, clip: the tiny model's
    normalized clip (C, clip_frames), rounded: the 7-digit rounding of vectors_sampler."""
    noise_fn = lambda k: rng.batch_noise(seed, k, batch, C, frames)  # noqa: E731
    trace = []

    def cb(k, x_next, x0):
        if k <= 3:
            trace.append({"k": k, "x0": rounded(x0), "x_next": rounded(x_next)})

    ts = solver_timesteps(diff.T, steps)
    z = dpmpp2m_sample(diff, ref, noise_fn, steps, callback=cb)
    t0 = variety_step(0.5, diff.T)
    x_start = diff.q_sample(start_windows(clip, seed, batch, frames), np.full(batch, t0), noise_fn(0))
    z_sdedit = dpmpp2m_sample(diff, ref, noise_fn, steps, x_start=x_start, t_start=t0)
    # The distilled sampler is DDIM with eta 0 on the student network (shared/DIFFUSION.md "Distilled
    # student"); any network will do for the arithmetic, so the tiny one stands in for a student.
    z_student = diff.ddim_sample(ref, noise_fn, steps, eta=0.0, x_start=x_start, t_start=t0)
    return {
        "about": "trainer/learn/solvers.py and DPM-Solver++(2M) of shared/DIFFUSION.md; net = tiny/model.onnx",
        "half_log_snr": {"t": CHECK_T, "value": [float(f"{half_log_snr(diff, t):.12g}") for t in CHECK_T]},
        "solver_timesteps": [{"T": T, "steps": K, "t_start": t, "ts": solver_timesteps(T, K, t)} for T, K, t in GRIDS],
        "run": {"seed": seed, "batch": batch, "frames": frames, "channels": C, "steps": steps, "timesteps": ts,
                "first_calls": trace, "final": rounded(z)},
        "sdedit": {"variety": 0.5, "t0": t0, "timesteps": solver_timesteps(diff.T, steps, t0),
                   "x_start": rounded(x_start), "final": rounded(z_sdedit)},
        "distilled": {"about": "sampler 'distilled' (DDIM, eta 0 whatever is asked) from the same SDEdit start, the tiny "
                               "net as the student", "variety": 0.5, "t0": t0, "steps": steps,
                      "timesteps": [t0] + [t for t in respaced_timesteps(diff.T, steps)[::-1] if t < t0],
                      "final": rounded(z_student)},
    }

"""Golden vectors of the sampler for the web side: shared/vectors/sampler.json and tiny/.

write(out_dir) writes a tiny committed model (out_dir/tiny/model.onnx + manifest.json: the
Denoiser with depth 2, width 8, its weights drawn from numpy's seeded generator, no training, so
the bytes depend on nothing but this code) and out_dir/sampler.json with: schedule checks,
respaced steps, the first rng values, and for seed 7, B = 2, 16 frames: the initial noise, the
first 3 DDIM and ancestral steps (net output x0 and the next state), and a whole 5-step DDIM run
denormalised, decoded (root translations, local rotations as 6D) and put through FK; and
out_dir/sdedit.json: the variety rules (trainer/learn/sdedit.py) and a whole 5-step DDIM run of the
tiny net started from its clip noised to the step of variety 0.5; and out_dir/solver.json:
DPM-Solver++(2M)'s vectors (trainer.contract.vectors_solver); and out_dir/inpaint.json:
conditioning by inpainting (trainer.contract.vectors_inpaint).

The reference net runs in float64 torch on the float32-rounded state, so the numbers are the
same on every machine to ~1e-15 and survive rounding to 7 significant digits; onnxruntime
matches them within 1e-5 (tests/python/test_export.py).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..learn.config import TrainConfig
from ..learn.diffusion import Diffusion, respaced_timesteps
from ..motion.features import FeatureSpec, decode, encode, make_spec
from ..motion.fk import end_site_positions, fk
from ..io_utils import atomic_write_bytes, atomic_write_json
from ..motion.motion import Skeleton
from ..learn import rng

TINY = TrainConfig(depth=2, width=8, kernel=3, expansion=2, time_dim=8, drop_path=0.0, seed=0)
SEED, BATCH, FRAMES, STEPS = 7, 2, 16, 5
CHECK_T = [0, 1, 2, 10, 100, 500, 998, 999]


def _r(a) -> list:
    """Round to 7 significant digits (the web side's tolerance is 1e-4)."""
    return np.vectorize(lambda v: float(f"{v:.7g}"))(np.asarray(a, dtype=np.float64)).tolist()


def tiny_net(channels: int):
    """The tiny Denoiser with weights from numpy's default_rng(0): normal / sqrt(fan-in)."""
    import torch

    from ..learn.model import Denoiser

    net = Denoiser(channels, TINY).eval()
    g = np.random.default_rng(0)
    with torch.no_grad():
        for name, p in net.named_parameters():
            fan_in = int(np.prod(p.shape[1:])) if p.dim() > 1 else 1
            scale = 0.5 / np.sqrt(fan_in) if p.dim() > 1 else 0.1
            base = 1.0 if name.endswith("norm.weight") else 0.0
            p.copy_(torch.tensor(base + scale * g.standard_normal(p.shape), dtype=torch.float32))
    return net


def _schedule_checks(d: Diffusion) -> dict:
    names = ["betas", "alphas_cumprod", "alphas_cumprod_prev", "posterior_variance",
             "posterior_log_variance_clipped", "posterior_mean_coef1", "posterior_mean_coef2"]
    return {"t": CHECK_T, **{n: [float(f"{getattr(d, n)[t]:.12g}") for t in CHECK_T] for n in names},
            "describe": d.describe()}


def _rng_checks() -> dict:
    out = {}
    for s in (0, 12345):
        out[str(s)] = {"uniform": [float(v) for v in rng.uniform(s, np.arange(16))],
                       "gaussian": [float(f"{v:.15g}") for v in rng.gaussian(s, 0, 16)],
                       "sample_seed": [rng.sample_seed(s, b) for b in range(4)]}
    return out


def sdedit_vectors(diff: Diffusion, ref, clip: np.ndarray, C: int) -> dict:
    """The variety rules on a few values, and a tiny-net SDEdit run (seed 7, B = 2, 16 frames of a
    48-frame clip, variety 0.5, 5 DDIM steps) with its start windows, t0 and final x0."""
    from ..learn.sdedit import clip_offset, clip_window, start_windows, variety_step

    varieties = [0.0, 0.001, 0.25, 0.5, 0.9, 0.999, 1.0]
    steps = {str(T): [variety_step(v, T) for v in varieties] for T in (1000, 100, 7)}
    offsets = [[s, F, clip_offset(s, F)] for s in (0, 1, 123456789, 4294967295) for F in (1, 48, 1000)]
    t0 = variety_step(0.5, diff.T)
    windows = start_windows(clip, SEED, BATCH, FRAMES)
    noise_fn = lambda k: rng.batch_noise(SEED, k, BATCH, C, FRAMES)  # noqa: E731
    x_start = diff.q_sample(windows, np.full(BATCH, t0), noise_fn(0))
    z = diff.ddim_sample(ref, noise_fn, steps=STEPS, eta=0.0, x_start=x_start, t_start=t0)
    return {"about": "trainer/learn/sdedit.py and the SDEdit start of shared/DIFFUSION.md; net = tiny/model.onnx",
            "varieties": varieties, "variety_step": steps, "clip_offset": offsets,
            "wrap": {"clip": _r(clip[:2, :5]), "frames": 7, "offset": 3, "window": _r(clip_window(clip[:2, :5], 7, 3))},
            "run": {"seed": SEED, "batch": BATCH, "frames": FRAMES, "channels": C, "ddim_steps": STEPS, "variety": 0.5,
                    "t0": t0, "clip": _r(clip), "offsets": [clip_offset(rng.sample_seed(SEED, b), clip.shape[1]) for b in range(BATCH)],
                    "x_start": _r(x_start), "final": _r(z)}}


def write(out_dir: Path) -> list[Path]:
    """Write out_dir/tiny/{model.onnx, manifest.json} and out_dir/sampler.json; returns the paths."""
    import torch

    from ..learn.export import export_onnx
    from ..learn.manifest import build_manifest
    from ..learn.clip import normalization
    from .vectors import small_motion

    out_dir = Path(out_dir)
    motion = small_motion(48)
    spec = make_spec(motion, "6d", "heading", up_axis=1)
    x, start = encode(motion, spec)
    mean, std = normalization(x, spec, TINY.std_floor)
    C = spec.num_channels
    net = tiny_net(C)
    onnx_bytes, model = export_onnx(net, C, TINY)
    diff = Diffusion(TINY.schedule, TINY.timesteps)
    manifest = build_manifest(
        name="tiny", skeleton=motion.skeleton, frame_time=motion.frame_time, source_frame_time=motion.frame_time,
        spec=spec, mean=mean, std=std, start=start, diffusion=diff.describe(), model=model,
        # the module's name before trainer/ had subpackages: kept, so the committed vectors stay byte-identical
        training={"source_file": "trainer.vectors.small_motion(48)", "clip_frames": motion.num_frames,
                  "config": TINY.to_json(), "steps": 0, "date": "2026-01-01T00:00:00+00:00",
                  "note": "untrained: weights from numpy default_rng(0), for golden vectors only"},
        sampling={"steps": STEPS, "eta": 0.0})
    net64 = net.double()

    def ref(xb: np.ndarray, tb: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net64(torch.from_numpy(xb.astype(np.float64)), torch.from_numpy(tb.astype(np.float64))).numpy()

    noise_fn = lambda k: rng.batch_noise(SEED, k, BATCH, C, FRAMES)  # noqa: E731
    trace = {"ddim": [], "ancestral": []}

    def recorder(key, ts):
        def cb(k, x_next, x0):
            if k <= 3:
                trace[key].append({"k": k, "t": ts[k - 1], "x0": _r(x0), "x_next": _r(x_next)})
        return cb

    ddim_ts = respaced_timesteps(diff.T, STEPS)[::-1]
    z = diff.ddim_sample(ref, noise_fn, steps=STEPS, eta=0.0, callback=recorder("ddim", ddim_ts))
    anc_ts = list(range(diff.T - 1, -1, -1))
    x_anc = noise_fn(0)
    for k, t in enumerate(anc_ts[:3], start=1):
        x_anc, x0 = diff.p_sample(ref, x_anc, t, noise_fn(k))
        recorder("ancestral", anc_ts)(k, x_anc, x0)
    skel = Skeleton.from_json(manifest["skeleton"])
    fs = FeatureSpec.from_json(manifest["features"])
    finals = []
    for b in range(BATCH):
        xb = z[b] * std[:, None] + mean[:, None]
        trans, rots = decode(xb, fs, skel)
        pos, glob = fk(skel.parents, trans, rots)
        pos = np.concatenate([pos, end_site_positions(skel, pos, glob)], axis=1)
        finals.append({"z": _r(z[b]), "x": _r(xb), "root_translation": _r(trans[:, 0]),
                       "rotations_6d": _r(np.concatenate([rots[..., :, 0], rots[..., :, 1]], axis=-1)),
                       "fk_positions": _r(pos)})
    doc = {
        # the module's name before trainer/ had subpackages: kept, so the committed vectors stay byte-identical
        "about": "trainer/vectors_sampler.py; definitions in shared/DIFFUSION.md; net = tiny/model.onnx",
        "schedule": _schedule_checks(diff),
        "schedule_linear": _schedule_checks(Diffusion("linear", 1000)),
        "respaced_timesteps": {"T": diff.T, "K5": respaced_timesteps(diff.T, 5), "K1": respaced_timesteps(diff.T, 1),
                               "K50": respaced_timesteps(diff.T, 50)},
        "rng": _rng_checks(),
        "run": {"seed": SEED, "batch": BATCH, "frames": FRAMES, "channels": C, "ddim_steps": STEPS, "eta": 0.0,
                "sample_seeds": [rng.sample_seed(SEED, b) for b in range(BATCH)],
                "initial_noise": _r(noise_fn(0)),
                "ancestral_step1_noise": _r(noise_fn(1)),
                "ddim_first_steps": trace["ddim"], "ancestral_first_steps": trace["ancestral"],
                "final": finals, "fk_order": "joints then End Sites (Skeleton.end_site_list order)"},
    }
    clip = (x - mean[:, None]) / std[:, None]  # the tiny model's training clip, normalized (C, 48)
    atomic_write_json(out_dir / "sdedit.json", sdedit_vectors(diff, ref, clip, C))
    from .vectors_solver import solver_vectors

    atomic_write_json(out_dir / "solver.json", solver_vectors(diff, ref, clip, C, SEED, BATCH, FRAMES, STEPS, _r))
    from .vectors_inpaint import inpaint_vectors

    atomic_write_json(out_dir / "inpaint.json",
                      inpaint_vectors(diff, ref, clip, manifest, spec, SEED, BATCH, FRAMES, STEPS, _r))
    tiny = out_dir / "tiny"
    atomic_write_bytes(tiny / "model.onnx", onnx_bytes)
    atomic_write_json(tiny / "manifest.json", manifest)
    atomic_write_json(out_dir / "sampler.json", doc)
    return [tiny / "model.onnx", tiny / "manifest.json", out_dir / "sampler.json", out_dir / "sdedit.json",
            out_dir / "solver.json", out_dir / "inpaint.json"]

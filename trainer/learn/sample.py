"""The sample command and generate(): exported model folder -> new BVH motions.

    python -m trainer sample DIR --n 5 [--seconds S] [--steps K] [--seed S] [--eta E] [--variety V] [--takes K]
                                 [--sampler dpmpp2m|ddim|ancestral] [--at-clip-start] --out OUTDIR
                                 [--source FILE.bvh] [--keep SRC_START:SRC_END@OUT_START ...]
                                 [--joints NAME,...] [--path line|circle:R|points:FILE.json] [--speed U]

--keep, --joints, --path: directed generation by inpainting (shared/DIFFUSION.md "Conditioning by
inpainting", trainer/learn/inpaint.py, the request built by trainer/learn/edit_request.py).

--variety defaults to the model's calibrated manifest sampling.variety (trainer.learn.calibrate_variety),
--takes to its sampling.takes (each motion the kept one of that many takes, trainer/learn/takes.py),
--sampler and --steps to its sampling.sampler and sampling.steps (trainer.learn.calibrate_steps).

numpy + onnxruntime only (no torch), so it is exactly what the browser does: noise from
trainer.learn.rng (shared/DIFFUSION.md), the sampler of trainer.learn.diffusion, denormalise with the
manifest's stats, decode the features, write BVH with the training clip's hierarchy and frame
rate. Sample b of seed S is the same motion however many samples are asked for.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from .diffusion import Diffusion
from .inpaint import Inpaint, fixed_joints, start_clean
from .inpaint_joins import join_width, restore_and_blend
from ..errors import UserError
from ..motion.features import FeatureSpec, decode
from .manifest import load_model_dir
from ..motion.motion import Motion, Skeleton, from_local_transforms
from .rng import batch_noise
from .sdedit import start_windows, variety_step
from .smoothing import smooth_time, smoothing_for
from .solvers import SAMPLERS, dpmpp2m_sample

MODES = (*SAMPLERS, "ancestral")  # --sampler (alias --mode): the few-step solver, respaced DDIM, the student, or all T steps


class OnnxNet:
    """net(x (B, C, L) float32, t (B,) float32) -> x0 (B, C, L) float32 on onnxruntime CPU.
    onnx_path: a model.onnx path or its bytes; threads: intra-op threads (0 = onnxruntime's
    default, one per core)."""

    def __init__(self, onnx_path: str | Path | bytes, threads: int = 1):
        import onnxruntime as ort

        opts = ort.SessionOptions()
        if threads:
            opts.intra_op_num_threads = threads
        model = onnx_path if isinstance(onnx_path, bytes) else str(onnx_path)
        self.session = ort.InferenceSession(model, sess_options=opts, providers=["CPUExecutionProvider"])

    def __call__(self, x: np.ndarray, t: np.ndarray) -> np.ndarray:
        return self.session.run(["x0"], {"x": np.ascontiguousarray(x, dtype=np.float32),
                                         "t": np.ascontiguousarray(t, dtype=np.float32)})[0]


def sample_features(manifest: dict, net, n: int, frames: int, steps: int = 50, seed: int = 0, eta: float = 0.0,
                    mode: str = "ddim", progress: bool = False, callback=None, variety: float = 1.0,
                    clip: np.ndarray | None = None, inpaint: Inpaint | None = None) -> np.ndarray:
    """Normalised features (n, C, frames) float64 of samples 0..n-1 of `seed`. variety below 1:
    start from the normalized clip features `clip` (C, clip_frames) noised to the variety's step
    (trainer/learn/sdedit.py); not in ancestral mode. inpaint: (n, C, frames) fixed values and
    mask, applied after every network call; an SDEdit start noises the clip with the fixed values
    put in (trainer/learn/inpaint.py)."""
    C = manifest["features"]["num_channels"]
    lo = manifest["model"]["min_frames"]
    if frames < lo:
        raise UserError(f"asked for {frames} frames; this model needs at least {lo} (model.min_frames)")
    if mode not in MODES:
        raise UserError(f"--sampler: expected one of {', '.join(MODES)}, got {mode!r}")
    if inpaint is not None and inpaint.mask.shape != (n, C, frames):
        raise ValueError(f"inpaint: mask {inpaint.mask.shape}, the samples are {(n, C, frames)}")
    if inpaint is not None and inpaint.width is None:  # the joins of every replaced x0 blended (DIFFUSION.md)
        inpaint = dataclasses.replace(inpaint, width=join_width(manifest))
    diff = Diffusion.from_json(manifest["diffusion"])
    noise_fn = lambda k: batch_noise(seed, k, n, C, frames)  # noqa: E731
    t0 = variety_step(variety, diff.T)
    if t0 is not None and mode == "ancestral":
        raise UserError("--variety below 1 needs --sampler ddim or dpmpp2m")
    if mode == "ancestral":
        return diff.p_sample_loop(net, noise_fn, progress=progress, callback=callback, inpaint=inpaint)
    x_start = None
    if t0 is not None:
        if clip is None or clip.shape[0] != C:
            raise UserError("--variety below 1 starts from the training clip's features (manifest clip.features, "
                            "clip.f32), which this model folder lacks")
        clean = start_clean(start_windows(clip, seed, n, frames), inpaint)
        x_start = diff.q_sample(clean if inpaint is None else inpaint.blend_start(clean), np.full(n, t0),
                                noise_fn(0))
    if mode == "dpmpp2m":  # trainer/learn/solvers.py; deterministic, eta does not apply
        return dpmpp2m_sample(diff, net, noise_fn, steps, x_start=x_start, t_start=t0, callback=callback,
                              inpaint=inpaint)
    if mode == "distilled":  # DDIM over the steps the student was trained for, deterministic
        check_student_steps(manifest, steps)
        eta = 0.0
    return diff.ddim_sample(net, noise_fn, steps=steps, eta=eta, progress=progress, callback=callback,
                            x_start=x_start, t_start=t0, inpaint=inpaint)


def check_student_steps(manifest: dict, steps: int) -> dict:
    """The manifest's model.student for sampling "distilled" with `steps`; UserError when the model
    has none or was distilled for another count."""
    student = manifest["model"].get("student")
    if not student:
        raise UserError("--sampler distilled: this model has no student network (manifest model.student); "
                        "make one with python -m trainer distill DIR")
    if steps != student["steps"]:
        raise UserError(f"--sampler distilled: the student was distilled for {student['steps']} steps, "
                        f"asked for {steps}, the only count it runs")
    return student


def network_for(model_dir, manifest: dict, mode: str, threads: int = 1) -> "OnnxNet":
    """The network a sampler runs: model.student's file for "distilled", else model.file."""
    student = manifest["model"].get("student")
    name = student["file"] if mode == "distilled" and student else manifest["model"]["file"]
    path = Path(model_dir) / name
    if not path.is_file():
        raise UserError(f"{path}: missing from the model folder (manifest model{'.student' if name != manifest['model']['file'] else ''}.file)")
    return OnnxNet(path, threads)


def clip_features(model_dir, manifest: dict) -> np.ndarray | None:
    """The model folder's normalized clip features (C, clip_frames) float64, or None without clip.f32."""
    name = manifest.get("clip", {}).get("features")
    path = Path(model_dir) / name if name else None
    if path is None or not path.is_file():
        return None
    C, F = manifest["features"]["num_channels"], manifest["training"]["clip_frames"]
    z = np.fromfile(path, dtype="<f4")
    if z.size != C * F:
        raise UserError(f"{path}: {z.size} float32 values, the manifest says {C} channels x {F} frames = {C * F}")
    return z.reshape(C, F).astype(np.float64)


def to_motion(manifest: dict, z: np.ndarray, start: dict | None = None) -> Motion:
    """One sample's normalised features (C, L) -> Motion at the training frame rate. start:
    {"position", "yaw"} of frame 0 (default: the origin, yaw 0)."""
    spec = FeatureSpec.from_json(manifest["features"])
    skel = Skeleton.from_json(manifest["skeleton"])
    norm = manifest["normalization"]
    x = z * np.asarray(norm["std"])[:, None] + np.asarray(norm["mean"])[:, None]
    trans, rots = decode(x, spec, skel, start)
    return from_local_transforms(skel, trans, rots, manifest["frame_time"])


def generate(model_dir, n: int, frames: int | None = None, steps: int = 50, seed: int = 0, eta: float = 0.0,
             mode: str = "ddim", progress: bool = True, start: dict | None = None,
             smoothing: float | None = None, variety: float | None = None,
             inpaint: Inpaint | None = None, takes: int | None = None) -> list[Motion]:
    """n new motions from the model folder; frames defaults to the training clip's length.
    smoothing: Gaussian sigma over time in frames (trainer/learn/smoothing.py); None = the manifest's
    for the variety (smoothing_for: sampling.smoothing_by_variety, else sampling.smoothing, else 0).
    variety: 1 = from pure noise, below 1 = from the noised clip (trainer/learn/sdedit.py); None =
    the manifest's sampling.variety (calibrated by trainer.learn.calibrate_variety; 1 when it has
    none, in ancestral mode or without clip.f32).
    mode: "ddim" (the default, the reference), "dpmpp2m" (trainer/learn/solvers.py), "distilled" (the
    folder's student network, trainer/learn/distill.py; steps must be its model.student.steps) or "ancestral".
    inpaint: fixed values and mask (n, C, frames) (trainer/learn/inpaint.py, built from a request by
    trainer/learn/edit_request.py); its start state is used when `start` is None.
    takes: each motion the kept one of this many takes (trainer/learn/takes.py); None = the manifest's
    sampling.takes (1 when it has none); an inpainting request draws one."""
    from .takes import takes_for

    manifest, _ = load_model_dir(model_dir)
    frames = int(frames or manifest["training"]["clip_frames"])
    clip = clip_features(model_dir, manifest)
    if variety is None:
        variety = default_variety(manifest, clip is not None, mode)
    takes, reference = takes_for(model_dir, manifest, 1 if inpaint is not None else takes)
    motions, line = sample_takes(manifest, network_for(model_dir, manifest, mode), n, frames, steps, seed, eta, mode,
                                 progress, takes=takes, reference=reference,
                                 variety=variety, clip=clip, smoothing=smoothing, start=start, inpaint=inpaint)
    if progress and line:
        print(line)
    return motions


def sample_motions(manifest: dict, net, n: int, frames: int, steps: int = 50, seed: int = 0, eta: float = 0.0,
                   mode: str = "ddim", progress: bool = False, *, variety: float = 1.0,
                   clip: np.ndarray | None = None, smoothing: float | None = None,
                   start: dict | None = None, inpaint: Inpaint | None = None) -> list[Motion]:
    """sample_features, smoothed over time (sigma `smoothing` in frames; None = the manifest's for
    this variety, trainer.learn.smoothing.smoothing_for) and decoded: n Motions at the training
    frame rate, as the app makes them. inpaint: the fixed values are put back after smoothing, the joins blended
    (trainer/learn/inpaint_joins.py), and the motions start at its start state when `start` is None."""
    z = sample_features(manifest, net, n, frames, steps, seed, eta, mode, progress, variety=variety, clip=clip,
                        inpaint=inpaint)
    if smoothing is None:
        smoothing = smoothing_for(manifest.get("sampling", {}), variety)
    z = restore_and_blend(smooth_time(z, smoothing), inpaint, join_width(manifest))  # fixed values back, joins blended
    if start is None and inpaint is not None:
        start = inpaint.start
    return [to_motion(manifest, z[b], start) for b in range(n)]


def sample_takes(manifest: dict, net, n: int, frames: int, steps: int = 50, seed: int = 0, eta: float = 0.0,
                 mode: str = "ddim", progress: bool = False, *, takes: int = 1, reference: Motion | None = None,
                 **kwargs) -> tuple[list[Motion], str]:
    """sample_motions (kwargs: its keyword arguments) with every motion the kept one of `takes` takes
    against the training clip `reference` (trainer/learn/takes.py), and the line that says what
    was kept ("" for one take). An inpainting request (kwargs inpaint) draws one take."""
    from .takes import draw_best

    if kwargs.get("inpaint") is not None:
        takes = 1
    draw = lambda s: sample_motions(manifest, net, n, frames, steps, s, eta, mode, progress, **kwargs)  # noqa: E731
    return draw_best(draw, seed, takes, reference, int(manifest["features"]["up_axis"]))


def restore_locked(locked: list[Motion], generated: list[Motion], manifest: dict,
                   inpaint: Inpaint | None) -> list[Motion]:
    """After foot locking: on every fixed frame, the local rotations of the joints whose rotation
    channels are fixed are taken back from the motion as generated (whose fixed values are the
    source's), so the fixed values win over locking."""
    if inpaint is None:
        return locked
    from ..motion.footlock import with_rotations
    from ..motion.motion import local_transforms

    spec = FeatureSpec.from_json(manifest["features"])
    out = []
    for b, (m, g) in enumerate(zip(locked, generated)):
        fixed = fixed_joints(inpaint.mask[b], spec)
        if not fixed or m is g:
            out.append(m)
            continue
        _, rots = local_transforms(m)
        _, gen = local_transforms(g)
        for j, frames in fixed:
            rots[frames, j] = gen[frames, j]
        out.append(with_rotations(m, rots, sorted(j for j, _ in fixed)))
    return out


def default_variety(manifest: dict, has_clip: bool = True, mode: str = "ddim") -> float:
    """The model's default variety: manifest sampling.variety, 1 (from pure noise) when it has none.
    It applies only where there is an SDEdit start: without the clip's features (has_clip False)
    or in ancestral mode the default is 1 whatever the manifest says."""
    if not has_clip or mode == "ancestral":
        return 1.0
    return float(manifest.get("sampling", {}).get("variety", 1.0))


def default_sampler(manifest: dict, sampler: str | None = None, steps: int | None = None) -> tuple[str, int]:
    """(sampler, steps) for what the user gave (None: not given): the model's calibrated
    sampling.sampler and sampling.steps (trainer.learn.calibrate_steps), DDIM and 50 without them;
    a sampler other than the model's gets 50 steps unless steps are given ("distilled" its student's,
    the sampler of a distilled folder's sampling.solver that solver's calibrated steps);
    steps given without a sampler on a model whose default is its student, and not the student's
    count, run DPM-Solver++(2M) with that many calls (the student runs only its own count)."""
    sampling = manifest.get("sampling", {})
    own = sampling.get("sampler", "ddim")
    student = manifest.get("model", {}).get("student")
    if sampler is None and own == "distilled" and steps is not None and student and steps != student["steps"]:
        sampler = "dpmpp2m"  # the student runs only its own count: another count is the solver's, on the model's network
    sampler = sampler or own
    if steps is None:
        if sampler == "distilled" and student:
            steps = int(student["steps"])  # the only count the student was trained for
        elif sampler == own:
            steps = int(sampling.get("steps", 50))
        else:
            solver = sampling.get("solver") or {}
            steps = int(solver["steps"]) if sampler == solver.get("sampler") else 50
    return sampler, int(steps)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model_dir", help="model folder (manifest.json + model.onnx)")
    p.add_argument("--n", type=int, default=5, help="number of motions")
    p.add_argument("--seconds", type=float, default=None, help="length (default: the training clip's)")
    p.add_argument("--steps", type=int, default=None,
                   help="network calls (dpmpp2m) or respaced steps (ddim); default: the model's calibrated "
                        "sampling.steps with its sampling.sampler, else 50")
    p.add_argument("--seed", type=int, default=0, help="noise seed; the same seed gives the same motions")
    p.add_argument("--eta", type=float, default=0.0, help="DDIM eta: 0 deterministic, 1 ancestral-like")
    p.add_argument("--variety", type=float, default=None,
                   help="1: fully new motions from noise; lower: start from the training clip noised less, "
                        "0 = as close to the clip as the model goes (needs clip.f32 in the folder, not ancestral); "
                        "default: the model's calibrated sampling.variety (1 when it has none)")
    p.add_argument("--takes", type=int, default=None, metavar="K",
                   help="draw every motion K times and keep, of the takes that show nearly as much of the training clip as "
                        "the best one, the most novel (K times the "
                        "network calls; 1 = every first take; not with --keep, --joints, --path, --combine-with); "
                        "default: the model's sampling.takes (1 when it has none)")
    p.add_argument("--sampler", "--mode", dest="mode", choices=list(MODES), default=None,
                   help="dpmpp2m: DPM-Solver++(2M), --steps network calls; ddim: respaced over --steps (50: the "
                        "reference); distilled: DDIM with the model's few-step student (trainer distill), its own steps; "
                        "ancestral: all T posterior steps; default: the model's sampling.sampler, else ddim")
    p.add_argument("--smoothing", type=float, default=None,
                   help="Gaussian sigma over time in frames applied before decoding (default: the manifest's for the variety)")
    p.add_argument("--at-clip-start", action="store_true", help="start where the training clip starts (default: origin, yaw 0)")
    p.add_argument("--no-foot-lock", action="store_true",
                   help="write the motions as generated, without holding planted feet (shared/FOOTLOCK.md)")
    p.add_argument("--source", default=None, metavar="FILE.bvh",
                   help="the motion --keep copies from: a BVH on the model's skeleton (default: the model's own clip, clip.f32)")
    p.add_argument("--keep", action="append", default=None, metavar="SRC_START:SRC_END@OUT_START",
                   help="copy the source's seconds SRC_START..SRC_END into the output at OUT_START and generate the "
                        "rest around it (repeatable: two make an in-between, one of a single frame a keyframe)")
    p.add_argument("--joints", default=None, metavar="NAME[,NAME...]",
                   help="--keep (or --combine-with) fixes only these joints and their subtrees of the source (the root's channels only when the root is named)")
    p.add_argument("--combine-with", default=None, metavar="FILE.bvh",
                   help="body parts: --joints (and below) of the source (--source, default the model's clip) with the "
                        "rest of this BVH, the joints where they meet generated to join them (no --keep or --path)")
    p.add_argument("--path", default=None, metavar="line|circle:RADIUS|points:FILE.json",
                   help="the root follows this ground path (points: JSON [[side, forward], ...] in the clip's units)")
    p.add_argument("--speed", type=float, default=None, metavar="UNITS_PER_S",
                   help="speed along --path in the clip's units per second (default: the clip's own mean ground speed)")
    p.add_argument("--out", required=True, help="folder for sample_00.bvh ...")


def run(args: argparse.Namespace) -> int:
    from ..motion.bvh import save_bvh

    if args.n < 1 or (args.steps is not None and args.steps < 1) or (args.takes is not None and args.takes < 1):
        raise UserError("--n, --steps and --takes must be at least 1")
    from .sample_checks import check_request

    manifest = check_request(args)  # every option, the model and --out, before any work
    args.mode, args.steps = default_sampler(manifest, args.mode, args.steps)
    edit = args.edit  # the inpainting request check_request built (trainer/learn/edit_request.py)
    frames = edit.frames if edit is not None else None
    if args.seconds is not None:
        frames = max(1, int(round(args.seconds / manifest["frame_time"])))
    frames = int(frames or manifest["training"]["clip_frames"])
    inpaint = edit.inpaint(args.n) if edit is not None else None
    if inpaint is not None:
        print(edit.line)
    # An edit starts where its request says (the path's start, else the kept source's with
    # --at-clip-start: edit_request.build_request); sample_motions takes it from inpaint.
    start = manifest["start"] if args.at_clip_start and inpaint is None else None
    if args.smoothing is not None and args.smoothing < 0:
        raise UserError("--smoothing must be at least 0")
    if args.variety is None:
        args.variety = default_variety(manifest, args.clip_z is not None, args.mode)
    if not (0.0 <= args.variety <= 1.0):
        raise UserError(f"--variety is {args.variety}, expected a number from 0 to 1")
    from .footlock_samples import clip_reference, lock_samples
    from .takes import takes_for

    if args.takes is not None and args.takes > 1 and inpaint is not None:
        raise UserError(f"--takes {args.takes}: directed generation (--keep, --joints, --path, --combine-with) draws one "
                        f"take per motion; its fixed values already tie it to the source")
    takes, reference = takes_for(args.model_dir, manifest, 1 if inpaint is not None else args.takes)
    motions, line = sample_takes(manifest, network_for(args.model_dir, manifest, args.mode), args.n, frames,
                                 args.steps, args.seed, args.eta, args.mode, True, takes=takes, reference=reference,
                                 variety=args.variety, clip=args.clip_z, smoothing=args.smoothing, start=start,
                                 inpaint=inpaint)
    if line:
        print(line)
    if not args.no_foot_lock:  # shared/FOOTLOCK.md
        locked, said = lock_samples(motions, clip_reference(args.model_dir, manifest), manifest["features"]["up_axis"])
        motions = restore_locked(locked, motions, manifest, inpaint)
        print(said)
    out = Path(args.out)
    for b, m in enumerate(motions):
        save_bvh(m, out / f"sample_{b:02d}.bvh")
    how = "all T steps" if args.mode == "ancestral" else f"{args.steps} steps"
    print(f"wrote {len(motions)} BVH files of {motions[0].num_frames} frames to {out} (variety {args.variety:g}, "
          f"{args.mode}, {how})")
    return 0

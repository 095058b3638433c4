"""Everything the sample command is asked, checked before any sampling: the model folder (the
manifest, and the ONNX model that onnxruntime must load and whose inputs and outputs must be the
manifest's, as the web's checkModelIO has it), the options, the size of the batch and the output
folder. Every problem is one UserError line; nothing is written before all of it has passed.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import UserError
from .manifest import MAX_VALUES, load_model_dir, model_io_problems


def open_session(onnx_path: Path, manifest: dict, threads: int = 1):
    """An onnxruntime session of the model file, checked against the manifest; UserError when
    onnxruntime cannot load it (empty, truncated, not ONNX) or its inputs or outputs disagree."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.log_severity_level = 3  # its own warnings would come before our one line
    try:
        session = ort.InferenceSession(str(onnx_path), sess_options=opts, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own classes for every kind of bad file
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise UserError(f"{onnx_path}: not a model onnxruntime can load ({first[:160]})") from None
    shapes = [list(i.shape) for i in session.get_inputs()]
    problems = model_io_problems(manifest, [i.name for i in session.get_inputs()],
                                 [o.name for o in session.get_outputs()], shapes)
    if problems:
        raise UserError(f"{onnx_path}: " + "; ".join(problems))
    return session


def _finite(name: str, v: float | None, lo: float, strict: bool = False) -> None:
    if v is None:
        return
    if not math.isfinite(v) or v < lo or (strict and v == lo):
        raise UserError(f"{name} is {v:g}, expected a finite number {'>' if strict else '>='} {lo:g}")


def check_out(out: str) -> None:
    """The output folder is a folder that can be written, or can be made: made and probed with a
    file, then what this made is removed again, so that a refusal later leaves nothing behind."""
    import tempfile

    p = Path(out)
    if p.exists() and not p.is_dir():
        raise UserError(f"--out {out}: is a file, expected a folder for the BVH files")
    made = []
    try:
        for d in reversed([p, *p.parents]):
            if not d.exists():
                d.mkdir()
                made.append(d)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        raise UserError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    finally:
        for d in reversed(made):
            d.rmdir()


def check_edit(args: argparse.Namespace, manifest: dict, clip):
    """The inpainting request of --keep/--joints/--path/--speed/--source (trainer/learn/edit_request.py),
    None without one; UserError for a piece outside the source, an unknown joint, a bad path, a
    length too short for the pieces, overlapping pieces or a source on another skeleton."""
    from .edit_request import build_request, combine_request

    keep, path = getattr(args, "keep", None), getattr(args, "path", None)
    joints, speed, source = getattr(args, "joints", None), getattr(args, "speed", None), getattr(args, "source", None)
    combine = getattr(args, "combine_with", None)
    if not keep and path is None and joints is None and speed is None and source is None and combine is None:
        return None
    frames = None if args.seconds is None else max(1, round(args.seconds / manifest["frame_time"]))
    lo = manifest["model"]["min_frames"]
    if frames is not None and frames < lo:
        raise UserError(f"--seconds {args.seconds:g} is {frames} frames; this model needs at least {lo} (model.min_frames)")
    if combine is not None:
        for name, v in (("--keep", keep), ("--path", path), ("--speed", speed)):
            if v is not None:
                raise UserError(f"--combine-with {combine}: takes the whole length of both motions, so {name} does not apply")
        request = combine_request(manifest, clip, frames, joints, source, combine, getattr(args, "at_clip_start", False))
        if request.frames < lo:
            raise UserError(f"--combine-with {combine}: {request.frames} frames in common; this model needs at least {lo} (model.min_frames)")
        return request
    return build_request(manifest, clip, frames, keep, joints, path, speed, source,
                         getattr(args, "at_clip_start", False))


def check_request(args: argparse.Namespace) -> dict:
    """The model folder's manifest once every option, the model and --out have been checked. Sets
    args.clip_z (the folder's normalized clip features, trainer.learn.sample.clip_features, read
    once here) and args.edit (check_edit)."""
    from .sample import check_student_steps, clip_features, default_sampler

    _finite("--seconds", args.seconds, 0.0, strict=True)
    _finite("--smoothing", args.smoothing, 0.0)
    _finite("--eta", args.eta, 0.0)
    manifest, onnx_path = load_model_dir(args.model_dir)
    T = manifest["diffusion"]["timesteps"]
    if args.mode != "ancestral" and args.steps is not None and args.steps > T:
        raise UserError(f"--steps is {args.steps}; this model's diffusion has {T} steps (diffusion.timesteps), "
                        f"so at most {T}")
    frames = manifest["training"]["clip_frames"]
    if args.seconds is not None:
        frames = max(1, round(args.seconds / manifest["frame_time"]))
    args.clip_z = clip_features(args.model_dir, manifest)
    args.edit = check_edit(args, manifest, args.clip_z)
    if args.edit is not None:
        frames = args.edit.frames
    C = manifest["features"]["num_channels"]
    if args.n * frames * C > MAX_VALUES:
        most = MAX_VALUES // (frames * C)
        ask = (f"ask for at most {most} of this length, or shorter ones" if most else
               f"one variation is at most {MAX_VALUES // C} frames ({MAX_VALUES // C * manifest['frame_time']:.0f} s)")
        raise UserError(f"--n {args.n} of {frames} frames x {C} channels is {args.n * frames * C:.3g} values, more "
                        f"than the {MAX_VALUES / 1e6:g} million that sampling works with (shared/limits.json): {ask}")
    open_session(onnx_path, manifest)
    sampler, steps = default_sampler(manifest, args.mode, args.steps)  # what run() will sample with
    if sampler == "distilled":
        open_session(Path(args.model_dir) / check_student_steps(manifest, steps)["file"], manifest)
    check_out(args.out)
    return manifest

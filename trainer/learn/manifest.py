"""manifest.json: the contract between the trainer and the web app (shared/manifest.schema.json).

build_manifest() assembles it from the pieces the trainer has; validate_manifest() checks it
against the schema and the cross-field rules the schema cannot express, naming the field and
both values on every mismatch; load_model_dir() reads a model folder back.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..motion.features import REPRESENTATION_SIZE, FeatureSpec
from ..motion.motion import Skeleton

ROOT = Path(__file__).resolve().parents[2]  # the repository
SCHEMA_PATH = ROOT / "shared" / "manifest.schema.json"
SCHEMA = json.loads(SCHEMA_PATH.read_text())
LIMITS = json.loads((ROOT / "shared" / "limits.json").read_text())
MAX_VALUES = int(LIMITS["max_values"])  # batch x frames x channels of one generation, as the web caps it
SLICE_SIZES = {"root_height": 1, "root_velocity": 2, "yaw_rate": 1, "position": 3, "contact": 1}  # rotations: the representation's
ROOT_KINDS = ("root_height", "root_velocity", "yaw_rate", "root_rotation")


def schema_limit(*path: str) -> float:
    """A bound the schema sets, e.g. schema_limit("frame_time", "maximum"): the trainer refuses to
    make a model beyond it. Path steps are property names, "$defs/NAME" as one step for a definition."""
    node = SCHEMA
    for key in path[:-1]:
        node = SCHEMA["$defs"][key[6:]] if key.startswith("$defs/") else node["properties"][key]
    return node[path[-1]]
MODELS_DIR = ROOT / "web" / "public" / "models"


def build_manifest(*, name: str, skeleton: Skeleton, frame_time: float, source_frame_time: float,
                   spec: FeatureSpec, mean: np.ndarray, std: np.ndarray, start: dict,
                   diffusion: dict, model: dict, training: dict, sampling: dict | None = None,
                   clip: dict | None = None) -> dict:
    """All arguments are plain values; mean and std are (C,) arrays. `diffusion` is the schedule
    description of trainer.learn.diffusion, `model` the ONNX description (file, inputs, outputs,
    receptive_field, min_frames, parameters, opset), `training` its provenance."""
    training = dict(training)
    training.setdefault("date", _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    m = {
        "format": "herd-manifest",
        "version": 1,
        "name": name,
        "skeleton": skeleton.to_json(),
        "frame_time": float(frame_time),
        "source_frame_time": float(source_frame_time),
        "features": spec.to_json(),
        "normalization": {"mean": [float(v) for v in mean], "std": [float(v) for v in std]},
        "start": {"position": [float(v) for v in start["position"]], "yaw": float(start["yaw"])},
        "diffusion": diffusion,
        "model": model,
        "training": training,
    }
    if sampling:
        m["sampling"] = sampling
    if clip:
        m["clip"] = clip
    validate_manifest(m)
    return m


def manifest_problems(m: dict) -> list[str]:
    """Every way `m` breaks the schema or the cross-field rules, as plain sentences."""
    import jsonschema

    schema = json.loads(SCHEMA_PATH.read_text())
    validator = jsonschema.Draft202012Validator(schema)
    problems = []
    for e in sorted(validator.iter_errors(m), key=lambda e: list(e.absolute_path)):
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        problems.append(f"{where}: {e.message}")
    if problems:
        return problems
    sk, ft = m["skeleton"], m["features"]
    J = len(sk["names"])
    for key in ("parents", "offsets", "channels"):
        if len(sk[key]) != J:
            problems.append(f"skeleton/{key}: has {len(sk[key])} entries, skeleton/names has {J}")
    for j, p in enumerate(sk["parents"]):
        if (j == 0) != (p == -1) or p >= j:
            problems.append(f"skeleton/parents/{j}: is {p}; the root must be joint 0 with parent -1 and every parent must come before its child")
    for i, e in enumerate(sk["end_sites"]):
        if e["parent"] >= J:
            problems.append(f"skeleton/end_sites/{i}/parent: is {e['parent']}, the skeleton has {J} joints")
    C = ft["num_channels"]
    off = 0
    for i, s in enumerate(ft["slices"]):
        if s["offset"] != off:
            problems.append(f"features/slices/{i} ({s['name']}): offset is {s['offset']}, the slices before it end at {off}")
        off = s["offset"] + s["size"]
        if s["joint"] is not None and s["joint"] >= J:
            problems.append(f"features/slices/{i} ({s['name']}): joint is {s['joint']}, the skeleton has {J} joints")
        elif s["kind"] not in ROOT_KINDS and not (s["joint"] or 0) >= 1:
            problems.append(f"features/slices/{i} ({s['name']}): joint is {s['joint']}, a {s['kind']} slice "
                            f"needs a joint from 1 to {J - 1}")
        size = SLICE_SIZES.get(s["kind"], REPRESENTATION_SIZE[ft["representation"]])
        if s["size"] != size:
            problems.append(f"features/slices/{i} ({s['name']}): size is {s['size']}, a {s['kind']} slice of "
                            f"representation {ft['representation']} has {size}")
    for i, (j, a, _v) in enumerate(ft["static_positions"]):
        if not (float(j).is_integer() and 1 <= j < J and a in (0, 1, 2)):
            problems.append(f"features/static_positions/{i}: is joint {j}, axis {a}; expected a joint from 1 to "
                            f"{J - 1} and an axis 0, 1 or 2")
    if off != C:
        problems.append(f"features/num_channels: is {C}, the slices add up to {off}")
    for key in ("mean", "std"):
        n = len(m["normalization"][key])
        if n != C:
            problems.append(f"normalization/{key}: has {n} values, features/num_channels is {C}")
    for io in m["model"]["inputs"][:1] + m["model"]["outputs"]:
        shape = io["shape"]
        if len(shape) != 3 or shape[1] != C:
            problems.append(f"model/{io['name']}: shape is {shape}, expected [\"B\", {C}, \"T\"] for {C} feature channels")
    for key in ("mean", "std"):
        bad = [k for k, v in enumerate(m["normalization"][key]) if not np.isfinite(v) or (key == "std" and v <= 0)]
        if bad:
            problems.append(f"normalization/{key}/{bad[0]}: is {m['normalization'][key][bad[0]]}, expected a finite "
                            f"number{' > 0' if key == 'std' else ''} ({len(bad)} such values)")
    steps = m.get("sampling", {}).get("steps")
    if steps is not None and steps > m["diffusion"]["timesteps"]:
        problems.append(f"sampling/steps: is {steps}, diffusion/timesteps is {m['diffusion']['timesteps']}; "
                        f"DDIM takes at most T steps")
    student, sampler = m["model"].get("student"), m.get("sampling", {}).get("sampler")
    if student and student["file"] == m["model"]["file"]:
        problems.append(f"model/student/file: is {student['file']!r}, the same file as model/file; the student is a second network")
    if sampler == "distilled" and not student:
        problems.append("sampling/sampler: is \"distilled\", but model/student names no student network")
    elif sampler == "distilled" and steps != student["steps"]:
        problems.append(f"sampling/steps: is {steps}, model/student/steps is {student['steps']}; the distilled "
                        f"sampler runs the steps its student was trained for")
    if "solver" in m.get("sampling", {}) and sampler != "distilled":
        problems.append(f"sampling/solver: is given with sampling/sampler {sampler or 'ddim'!r}; it is what a distilled "
                        f"folder samples with without its student, so it needs sampler \"distilled\"")
    if student and student["steps"] > m["diffusion"]["timesteps"]:
        problems.append(f"model/student/steps: is {student['steps']}, diffusion/timesteps is {m['diffusion']['timesteps']}")
    table = m.get("sampling", {}).get("smoothing_by_variety") or []
    for i in range(1, len(table)):
        if not table[i][0] > table[i - 1][0]:
            problems.append(f"sampling/smoothing_by_variety/{i}: variety {table[i][0]:g} after {table[i - 1][0]:g}; "
                            f"expected rising varieties")
            break
    needed = ["root_height", "root_velocity", "root_rotation"] + (["yaw_rate"] if ft["root_encoding"] == "heading" else [])
    for kind in needed:
        if not any(s["kind"] == kind for s in ft["slices"]):
            problems.append(f"features/slices: has no {kind} slice, which root_encoding \"{ft['root_encoding']}\" needs to decode")
    return problems


def model_io_problems(m: dict, input_names: list[str], output_names: list[str],
                      input_shapes: list[list] | None = None) -> list[str]:
    """Mismatches between the ONNX model's own inputs and outputs and the manifest's, as sentences
    (empty when they agree): web/src/core/manifest.ts checkModelIO, word for word. input_shapes: per
    model input its dims, numbers or symbolic names (onnxruntime gives None or a name for a free one)."""
    out = []
    want, want_out = [t["name"] for t in m["model"]["inputs"]], [t["name"] for t in m["model"]["outputs"]]
    show = lambda a: ", ".join(a) if a else "(none)"  # noqa: E731
    if want != list(input_names):
        out.append(f"the manifest names the model inputs {show(want)}, the model's are {show(input_names)}")
    if want_out != list(output_names):
        out.append(f"the manifest names the model outputs {show(want_out)}, the model's are {show(output_names)}")
    if input_shapes is None:
        return out
    C = m["features"]["num_channels"]
    is_num = lambda d: isinstance(d, int) and not isinstance(d, bool)  # noqa: E731
    for n, t in enumerate(m["model"]["inputs"]):
        if t["name"] not in input_names or input_shapes[list(input_names).index(t["name"])] is None:
            continue
        shape = input_shapes[list(input_names).index(t["name"])]
        if len(shape) != len(t["shape"]):
            out.append(f"the manifest says input {t['name']} has {len(t['shape'])} dimensions "
                       f"{json.dumps(t['shape'], separators=(',', ':'))}, the model's has {len(shape)} "
                       f"{json.dumps(shape, separators=(',', ':'))}")
            continue
        if n == 0 and is_num(shape[1]) and shape[1] != C:
            out.append(f"the manifest says {C} feature channels, the model's input {t['name']} has {shape[1]}")
        for k, d in enumerate(t["shape"]):
            if not (n == 0 and k == 1) and is_num(d) and is_num(shape[k]) and d != shape[k]:
                out.append(f"the manifest says dimension {k} of input {t['name']} is {d}, the model's is {shape[k]}")
    return out


def validate_manifest(m: dict, source: str = "manifest.json") -> None:
    problems = manifest_problems(m)
    if problems:
        raise UserError(f"{source}: " + "; ".join(problems))


def load_model_dir(folder: str | os.PathLike) -> tuple[dict, Path]:
    """(manifest, path of model.onnx) of a model folder; UserError when either is missing or bad."""
    folder = Path(folder)
    mpath = folder / "manifest.json"
    if not mpath.is_file():
        raise UserError(f"{mpath}: no manifest.json in this model folder")
    try:
        m = json.loads(mpath.read_text())
    except json.JSONDecodeError as e:
        raise UserError(f"{mpath}:{e.lineno}:{e.colno}: not valid JSON ({e.msg})") from None
    validate_manifest(m, str(mpath))
    onnx_path = folder / m["model"]["file"]
    if not onnx_path.is_file():
        raise UserError(f"{onnx_path}: the manifest names this model file, which does not exist")
    return m, onnx_path


def site_path(folder: str | os.PathLike) -> Path | None:
    """The folder's path relative to web/public/models/ (the models the web app lists), or None
    when it is elsewhere."""
    try:
        return Path(folder).resolve().relative_to(MODELS_DIR.resolve())
    except ValueError:
        return None


def register_model(folder: str | os.PathLike, manifest: dict) -> Path | None:
    """Add or update the model in web/public/models/index.json when `folder` is under
    web/public/models/; returns the index path, or None when the folder is elsewhere."""
    from ..io_utils import atomic_write_json

    rel = site_path(folder)
    if rel is None:
        return None
    index_path = MODELS_DIR / "index.json"
    index = {"default": None, "models": []}
    if index_path.is_file():
        index = json.loads(index_path.read_text())
    entry = {
        "name": manifest["name"],
        "path": rel.as_posix(),
        "source_file": manifest["training"]["source_file"],
        "joints": len(manifest["skeleton"]["names"]),
        "frames": manifest["training"]["clip_frames"],
        "fps": round(1.0 / manifest["frame_time"], 3),
        "date": manifest["training"]["date"],
    }
    index["models"] = [e for e in index["models"] if e["path"] != entry["path"]] + [entry]
    index["models"].sort(key=lambda e: e["name"])
    if not index.get("default"):
        index["default"] = entry["path"]
    atomic_write_json(index_path, index)
    return index_path

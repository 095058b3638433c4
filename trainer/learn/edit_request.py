"""A directed-generation request (shared/DIFFUSION.md "Conditioning by inpainting") from what the
user asked: the source motion, kept pieces, joints and a path -> one (C, L) x_known and mask, the
output length and the start state. Used by `python -m trainer sample` (--source, --keep, --joints,
--path, --speed, --combine-with; checked by trainer/learn/sample_checks.py before any sampling) and by the Python
API (trainer.learn.sample.generate(..., inpaint=request.inpaint(n))).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..motion.features import FeatureSpec, encode
from ..motion.motion import Skeleton
from .inpaint import Inpaint, context_guide, describe, keep_guide, keep_mask, merge, own_guide, pieces_length
from .inpaint_parts import combine_parts, joint_channels
from .inpaint_path import circle_points, clean_points, clip_travel, line_points, path_note, path_root, walk_share


@dataclass
class EditRequest:
    """x_known, mask: (C, frames) normalized features; start: the start state to decode from (None:
    the origin, yaw 0); line: what is fixed, in words; guide: (x_guide, guide) (C, frames), where an
    SDEdit start takes the generated values from (trainer.learn.inpaint.start_clean), or None."""

    x_known: np.ndarray
    mask: np.ndarray
    frames: int
    start: dict | None
    line: str
    guide: tuple[np.ndarray, np.ndarray] | None = None

    def inpaint(self, n: int) -> Inpaint:
        """The same request for each of n samples."""
        return Inpaint.for_batch(self.x_known, self.mask, n, self.start, self.guide)


def parse_keep(text: str) -> tuple[float, float, float]:
    """"SRC_START:SRC_END@OUT_START" (seconds) -> (src_start, src_end, out_start)."""
    try:
        src, out = text.split("@")
        a, b = src.split(":")
        piece = (float(a), float(b), float(out))
    except ValueError:
        raise UserError(f"--keep {text}: expected SRC_START:SRC_END@OUT_START in seconds, e.g. 0:1.5@2") from None
    if not all(math.isfinite(v) for v in piece):
        raise UserError(f"--keep {text}: expected finite numbers of seconds")
    return piece


def source_features(manifest: dict, clip_z: np.ndarray | None, source: str | None) -> tuple[np.ndarray, dict]:
    """The source motion as normalized features (C, F) on the model's layout and its start state.
    source None: the model folder's clip (clip_z, clip.f32; start manifest.start); else a BVH file
    on the model's skeleton (same joint names and parents), resampled to the model's frame rate,
    encoded with the manifest's FeatureSpec and normalized with its stats."""
    if source is None:
        if clip_z is None:
            raise UserError("--keep without --source starts from the model's clip (clip.f32), which this model "
                            "folder lacks; give --source FILE.bvh")
        return clip_z, manifest["start"]
    from ..motion.bvh import read_bvh
    from ..motion.resample import resample

    try:
        motion = read_bvh(source)
    except (OSError, ValueError) as e:
        raise UserError(f"--source {source}: {e}") from None
    skel = Skeleton.from_json(manifest["skeleton"])
    got = motion.skeleton
    if list(got.names) != list(skel.names) or [int(p) for p in got.parents] != [int(p) for p in skel.parents]:
        raise UserError(f"--source {source}: not on the model's skeleton (its {got.num_joints} joints and parents "
                        f"differ from the model's {skel.num_joints}); give a BVH of the model's own skeleton")
    ft = manifest["frame_time"]
    if abs(motion.frame_time - ft) > 1e-9 * ft:
        motion = resample(motion, 1.0 / ft)
    spec = FeatureSpec.from_json(manifest["features"])
    x, start = encode(motion, spec)
    norm = manifest["normalization"]
    return (x - np.asarray(norm["mean"])[:, None]) / np.asarray(norm["std"])[:, None], start


def read_points(path: str) -> np.ndarray:
    """A points file: JSON [[a, b], ...] or {"points": [[a, b], ...]} (ground components along side
    and forward0, file units)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise UserError(f"--path points:{path}: cannot read it as JSON ({e})") from None
    pts = data.get("points") if isinstance(data, dict) else data
    try:
        return clean_points(pts, f"--path points:{path}")
    except (TypeError, ValueError):
        raise UserError(f"--path points:{path}: expected [[a, b], ...] ground points") from None


def _denormalized(manifest: dict, z: np.ndarray) -> np.ndarray:
    norm = manifest["normalization"]
    return z * np.asarray(norm["std"])[:, None] + np.asarray(norm["mean"])[:, None]


def path_request(manifest: dict, path: str, speed: float | None, frames: int,
                 clip_z: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """x_known, mask (C, frames) and start of "--path line|circle:R|points:FILE.json" at `speed`
    (None: the clip's own mean ground speed); clip_z: the clip's normalized features, for that
    speed and the clip's travel direction phi."""
    ft = manifest["frame_time"]
    own, phi = clip_travel(_denormalized(manifest, clip_z), manifest["features"])
    if speed is None:
        speed = own / ft
        if not speed > 0:
            raise UserError(f"--path {path}: the clip does not move its root, so it has no speed of its own; give --speed")
    if not (math.isfinite(speed) and speed > 0):
        raise UserError(f"--speed is {speed:g}: expected a finite number of units per second above 0")
    closed = False
    if path == "line":
        pts = line_points(speed * ft * (frames - 1))
    elif path.startswith("circle:"):
        try:
            radius = float(path.split(":", 1)[1])
        except ValueError:
            raise UserError(f"--path {path}: expected circle:RADIUS, the radius in the clip's units") from None
        pts, closed = circle_points(radius), True
    elif path.startswith("points:"):
        pts = read_points(path.split(":", 1)[1])
    else:
        raise UserError(f"--path {path}: expected line, circle:RADIUS or points:FILE.json")
    return path_root(pts, frames, ft, speed, manifest["features"], manifest["normalization"], phi, closed)


def build_request(manifest: dict, clip_z: np.ndarray | None, frames: int | None, keep: list[str] | None = None,
                  joints: str | None = None, path: str | None = None, speed: float | None = None,
                  source: str | None = None, at_clip_start: bool = False) -> EditRequest | None:
    """The request of the sample command's --keep/--joints/--path/--speed/--source (None when none of
    --keep and --path is given). frames: --seconds in frames, None: the clip's length, or longer to
    fit the pieces. Every problem is one UserError line naming the option."""
    keep = keep or []
    if not keep and path is None:
        for name, v in (("--joints", joints), ("--speed", speed), ("--source", source)):
            if v is not None:
                raise UserError(f"{name} {v}: applies to --keep or --path pieces; give at least one --keep or a --path")
        return None
    if speed is not None and path is None:
        raise UserError(f"--speed {speed:g}: applies to a --path; give one")
    if joints is not None and not keep:
        raise UserError(f"--joints {joints}: applies to --keep pieces; give at least one --keep")
    ft = manifest["frame_time"]
    pieces = [parse_keep(k) for k in keep]
    names = [n.strip() for n in joints.split(",")] if joints is not None else None
    spec = FeatureSpec.from_json(manifest["features"])
    channels = joint_channels(spec, manifest["skeleton"], names) if names is not None else None
    src, src_start = source_features(manifest, clip_z, source) if pieces else (None, None)
    if frames is None:
        frames = max(int(manifest["training"]["clip_frames"]), pieces_length(pieces, ft))
    C = spec.num_channels
    x_known, mask = np.zeros((C, frames)), np.zeros((C, frames))
    start = guide = None
    if pieces:
        x_known, mask = keep_mask(src, pieces, ft, frames, channels)
        # an SDEdit start continues each piece as the source did, and a piece of some joints guides the
        # rest of its frames too (a piece of every channel fixes its frames whole)
        guide = context_guide(src, pieces, ft, frames)
        if channels is not None:
            guide = merge(guide, keep_guide(src, pieces, ft, frames))
        if not guide[1].any():
            guide = None
        start = src_start if at_clip_start else None
    keep_only = mask.copy()
    if path is not None:
        travel = clip_z if clip_z is not None else src
        if travel is None:
            raise UserError(f"--path {path}: needs the model's clip (clip.f32) for its speed and travel direction")
        px, pm, start = path_request(manifest, path, speed, frames, travel)
        x_known, mask = merge((x_known, mask), (px, pm))
    line = describe(keep_only, spec, manifest["skeleton"]["names"], path)
    if path is not None:  # a clip whose root does not walk glides along a path: say so
        line += path_note(walk_share(_denormalized(manifest, travel), manifest["features"]))
    return EditRequest(x_known, mask, frames, start, line, guide)


def combine_request(manifest: dict, clip_z: np.ndarray | None, frames: int | None, joints: str | None,
                    source: str | None, combine_with: str, at_clip_start: bool = False) -> EditRequest:
    """"--joints NAMES of --source (default: the model's clip) with the rest of --combine-with":
    trainer.learn.inpaint_parts.combine_parts on the two motions' first `frames` frames (None: as
    many as the shorter has), every channel fixed except the pose channels of the joints where the
    two parts meet, which the network generates to harmonize them. The root's path comes from the
    motion that gives the root (the source when the root is named), and so does the start state
    with --at-clip-start."""
    if joints is None:
        raise UserError(f"--combine-with {combine_with}: needs --joints, the joints (and below) taken from the source")
    names = [n.strip() for n in joints.split(",")]
    spec = FeatureSpec.from_json(manifest["features"])
    joint_channels(spec, manifest["skeleton"], names)  # an unknown joint: one line naming it
    a, a_start = source_features(manifest, clip_z, source)
    b, b_start = source_features(manifest, None, combine_with)
    L = min(a.shape[1], b.shape[1]) if frames is None else frames
    for what, x in (("--source " + (source or "(the model's clip)"), a), ("--combine-with " + combine_with, b)):
        if x.shape[1] < L:
            raise UserError(f"{what}: {x.shape[1]} frames, shorter than the {L} frames asked for; ask for fewer with --seconds")
    x_known, mask = combine_parts(a[:, :L], b[:, :L], spec, manifest["skeleton"], names)
    root_named = manifest["skeleton"]["names"][0] in names
    start = (a_start if root_named else b_start) if at_clip_start else None
    line = (f"edit: {', '.join(names)} (and below) from {source or 'the clip'} with the rest of {combine_with}, "
            f"{L} frames; {int((mask == 0).any(axis=1).sum())} channels where they meet generated")
    return EditRequest(x_known, mask, L, start, line, own_guide(x_known, mask))


"""Path following by inpainting (shared/DIFFUSION.md "Conditioning by inpainting", "Path"): a
ground-plane polyline and a speed become fixed root channels (root_velocity, yaw_rate) on every frame
and a start state, so that the decoded root walks the path and the network generates the body to
match. The same names as web/src/core/inpaint.ts.

Ground coordinates are (a, b) = components along `side` and `forward0` (shared/FEATURES.md), in the
clip's file units; angles in radians, 0 = facing forward0, positive turning forward0 toward side.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import UserError
from ..motion.features import FORWARD0
from .smoothing import smooth_time

CIRCLE_SEGMENTS = 128  # a circle is this many equal chords, closed
STILL = 0.1  # a clip whose net travel is under this x its mean ground speed does not travel: phi = 0
WALKS = 0.5  # a clip whose walk_share is below this does not walk: a path request says so
TURN_SECONDS = 0.15  # the heading is the path's direction smoothed over this Gaussian sigma (seconds):
# a polyline turns at its corners only, and a body whose heading jumps there jerks (docs/editing.md "Turning")


def ground_axes(up_axis: int) -> tuple[np.ndarray, np.ndarray]:
    """(side, forward0) as 3-vectors: forward0 = +Z (Y-up) or +Y (Z-up), side = up x forward0."""
    fwd = FORWARD0[int(up_axis)]
    return np.cross(np.eye(3)[int(up_axis)], fwd), fwd


def line_points(length: float) -> np.ndarray:
    """A straight path ahead: (0, 0) to (0, length), (2, 2)."""
    return np.array([[0.0, 0.0], [0.0, float(length)]])


def circle_points(radius: float, segments: int = CIRCLE_SEGMENTS) -> np.ndarray:
    """A closed circle of `radius` (> 0) through the origin, starting along forward0 and turning
    toward side: p_k = (R (1 - cos(2 pi k / N)), R sin(2 pi k / N)), k = 0..N (p_N = p_0), (N + 1, 2)."""
    if not radius > 0 or not math.isfinite(radius):
        raise UserError(f"--path circle:{radius:g}: the radius must be a finite number above 0")
    a = 2.0 * math.pi * np.arange(segments + 1) / segments
    p = np.stack([radius * (1.0 - np.cos(a)), radius * np.sin(a)], axis=1)
    p[-1] = p[0]
    return p


def clean_points(points, option: str = "--path") -> np.ndarray:
    """(K, 2) float64 with repeated consecutive points dropped; UserError when fewer than two
    distinct points remain or a value is not finite."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
        raise UserError(f"{option}: expected a list of [a, b] ground points (finite numbers), got shape {p.shape}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 0]) if len(p) else np.zeros(0, bool)
    p = p[keep]
    if len(p) < 2:
        raise UserError(f"{option}: a path needs at least two distinct points, got {len(p)}")
    return p


def path_length(points: np.ndarray) -> float:
    """Total length of the polyline (K, 2), file units."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def points_at(points: np.ndarray, s: np.ndarray, closed: bool) -> np.ndarray:
    """Ground points (n, 2) at arc lengths s (n,) along the polyline; closed: s wraps around its
    length, open: s must lie in [0, length]."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.mod(s, cum[-1]) if closed else np.clip(s, 0.0, cum[-1])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    u = (s - cum[k]) / seg[k]
    return points[k] + u[:, None] * (points[k + 1] - points[k])


def _root_velocity(x: np.ndarray, features: dict) -> np.ndarray:
    """(2, F-1) root_velocity of frames 0..F-2 of denormalized features (C, F) ((2, 1) zeros for one frame)."""
    s = next(s for s in features["slices"] if s["kind"] == "root_velocity")
    return np.asarray(x, dtype=np.float64)[s["offset"]:s["offset"] + 2, :-1] if x.shape[1] > 1 else np.zeros((2, 1))


def clip_travel(x: np.ndarray, features: dict) -> tuple[float, float]:
    """(mean ground speed in file units per frame, phi) of a clip's denormalized features (C, F):
    the mean over frames 0..F-2 of |root_velocity|, and the mean travel direction in the heading
    frame, phi = atan2(mean side velocity, mean forward velocity), 0 when the mean velocity is
    under STILL x the mean speed (the clip does not travel)."""
    v = _root_velocity(x, features)
    speed = float(np.linalg.norm(v, axis=0).mean())
    m = v.mean(axis=1)
    phi = float(math.atan2(m[0], m[1])) if np.linalg.norm(m) >= STILL * speed and speed > 0 else 0.0
    return speed, phi


def walk_share(x: np.ndarray, features: dict) -> float:
    """How much of its track a clip's root covers in one direction of the body's own frame: |mean
    root_velocity| over the mean |root_velocity| (frames 0..F-2) of its denormalized features
    (C, F), root_velocity being in the heading frame (the world's under root_encoding "world"). 1 for
    a walk, also one that turns; near 0 for a clip that sways or steps about in place; 0 when the
    root does not move."""
    v = _root_velocity(x, features)
    speed = float(np.linalg.norm(v, axis=0).mean())
    return float(np.linalg.norm(v.mean(axis=1)) / speed) if speed > 0 else 0.0


def path_note(share: float) -> str:
    """What a path request adds to its line when the clip's root does not walk (walk_share below
    WALKS): its body is carried along the path and its feet slide (docs/editing.md "Path
    following"). "" otherwise."""
    if share >= WALKS:
        return ""
    return (f"; the clip's root does not walk (its steps lead one way on {100 * share:.0f}% of its track), so on "
            "a path its body is carried along and its feet slide")


def wrap(x: np.ndarray) -> np.ndarray:
    """Angles (radians) into [-pi, pi]: atan2(sin x, cos x)."""
    return np.arctan2(np.sin(x), np.cos(x))


def path_root(points, frames: int, frame_time: float, speed: float, features: dict, normalization: dict,
              phi: float = 0.0, closed: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
    """x_known, mask (C, L = frames) and the start state of a path request.

    points: (K, 2) ground points (a, b) in file units; speed: file units per second (> 0); phi: the
    clip's mean travel direction in its heading frame (clip_travel). Frame i sits at arc length
    s_i = speed * frame_time * i (closed: wrapping). heading theta_i = psi_i - phi, psi_i the
    direction atan2(a, b) of p_{i+1} - p_i (frame L-1 repeats L-2's), unwrapped (each step
    wrap(psi_i - psi_{i-1}) added to the last) and smoothed over time (smooth_time, Gaussian sigma
    TURN_SECONDS / frame_time frames, ends clamped), so the body turns through a corner instead of
    at it while the root stays on the polyline; root_velocity_i =
    R_up(-theta_i)(p_{i+1} - p_i) as (side, forward) ("world": p_{i+1} - p_i), its last frame
    repeating L-2's; yaw_rate_i = wrap(theta_{i+1} - theta_i) (its last frame repeating L-2's).
    Both are normalized with `normalization` ({"mean", "std"}) and fixed on every frame; nothing
    else is. start: {"position": p_0 in 3D, "yaw": theta_0 (0 under "world")}."""
    p = clean_points(points)
    if not (speed > 0 and math.isfinite(speed)):
        raise UserError(f"--speed is {speed:g}: expected a finite number of units per second above 0")
    if frames < 2:
        raise UserError(f"a path needs at least 2 frames, got {frames}")
    step = speed * frame_time
    need, have = step * (frames - 1), path_length(p)
    if not closed and need > have * (1 + 1e-6):
        raise UserError(f"--path: {frames} frames at --speed {speed:g} cover {need:.4g} units, the path is only "
                        f"{have:.4g} long; ask for a lower --speed, fewer --seconds or a longer path")
    pts = points_at(p, step * np.arange(frames), closed)
    d = np.diff(pts, axis=0)  # (L-1, 2): (side, forward) per frame
    psi = np.arctan2(d[:, 0], d[:, 1])
    psi = np.cumsum(np.concatenate([psi[:1], wrap(np.diff(psi))]))  # unwrapped
    theta = smooth_time(np.concatenate([psi, psi[-1:]]), TURN_SECONDS / frame_time) - phi  # (L,)
    heading = features["root_encoding"] == "heading"
    if heading:
        c, s_ = np.cos(theta[:-1]), np.sin(theta[:-1])  # R_up(-theta) in (side, forward) coordinates
        vel = np.stack([c * d[:, 0] - s_ * d[:, 1], s_ * d[:, 0] + c * d[:, 1]], axis=0)
    else:
        vel = d.T
    C = int(features["num_channels"])
    x = np.zeros((C, frames))
    mask = np.zeros((C, frames))
    mean, std = np.asarray(normalization["mean"]), np.asarray(normalization["std"])
    for sl in features["slices"]:
        if sl["kind"] == "root_velocity":
            vals = np.concatenate([vel, vel[:, -1:]], axis=1)
        elif sl["kind"] == "yaw_rate":
            yaw = wrap(np.diff(theta))
            vals = np.concatenate([yaw, yaw[-1:]])[None]
        else:
            continue
        rows = slice(sl["offset"], sl["offset"] + sl["size"])
        x[rows] = (vals - mean[rows, None]) / std[rows, None]
        mask[rows] = 1.0
    side, fwd = ground_axes(features["up_axis"])
    start = {"position": (pts[0, 0] * side + pts[0, 1] * fwd).tolist(), "yaw": float(theta[0]) if heading else 0.0}
    return x, mask, start

"""Conditioning by inpainting (shared/DIFFUSION.md "Conditioning by inpainting"): the one rule every
sampler applies, and the masks of kept pieces of a source motion. The same names as
web/src/core/inpaint.ts.

Every edit (in-between, extension, keyframes, body parts, path) is one request: known values
`x_known` and a mask `mask`, both (B, C, L) in normalized feature space (the network's), mask 1 where
a value is fixed and 0 where it is generated. After each network call the sampler replaces the
predicted clean motion on the mask, `x0 = mask * x_known + (1 - mask) * x0`, and takes its step
with that x0; nothing else changes (no re-noising, no resampling: an edit costs exactly the network
calls of an unconditioned variation). Body parts: trainer/learn/inpaint_parts.py; paths:
trainer/learn/inpaint_path.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from .sdedit import round_half_up


@dataclass
class Inpaint:
    """One inpainting request for a batch: x_known and mask, both (B, C, L) float64 in normalized
    feature space; mask values 0 (generate) or 1 (fixed). start: the start state
    {"position": (3,), "yaw": radians} the motions are decoded from (a path's), or None. x_guide,
    guide: (B, C, L) or None, the values an SDEdit start begins from where guide is 1 and the mask 0
    (start_clean; context_guide, keep_guide). width: the join width W (inpaint_joins.join_width) over which apply
    blends the joins of every replaced x0; None: sample_features sets the manifest's, 0: no blend."""

    x_known: np.ndarray
    mask: np.ndarray
    start: dict | None = None
    x_guide: np.ndarray | None = None
    guide: np.ndarray | None = None
    width: int | None = None

    def __post_init__(self):
        self.x_known = np.asarray(self.x_known, dtype=np.float64)
        self.mask = np.asarray(self.mask, dtype=np.float64)
        if self.x_known.shape != self.mask.shape or self.mask.ndim != 3:
            raise ValueError(f"inpaint: x_known {self.x_known.shape} and mask {self.mask.shape} must both be (B, C, L)")
        if (self.x_guide is None) != (self.guide is None):
            raise ValueError("inpaint: x_guide and guide come together")
        if self.guide is not None:
            self.x_guide = np.asarray(self.x_guide, dtype=np.float64)
            self.guide = np.asarray(self.guide, dtype=np.float64)
            if self.x_guide.shape != self.mask.shape or self.guide.shape != self.mask.shape:
                raise ValueError(f"inpaint: x_guide {self.x_guide.shape} and guide {self.guide.shape} must be "
                                 f"the mask's {self.mask.shape}")

    @staticmethod
    def for_batch(x_known: np.ndarray, mask: np.ndarray, batch: int, start: dict | None = None,
                  guide: tuple[np.ndarray, np.ndarray] | None = None) -> "Inpaint":
        """The same (C, L) request for each of `batch` samples; guide: (x_guide, guide), both (C, L), or None."""
        tile = lambda a: np.repeat(np.asarray(a, dtype=np.float64)[None], batch, 0)  # noqa: E731
        return Inpaint(tile(x_known), tile(mask), start, *((tile(guide[0]), tile(guide[1])) if guide else (None, None)))

    def apply(self, x0: np.ndarray) -> np.ndarray:
        """The x0 a sampler steps with (B, C, L): inpaint_x0 with this request's values, then the joins
        blended over `width` frames (blend_joins), so that the next network call sees a motion that
        continues its kept runs."""
        return self.blend(inpaint_x0(x0, self.x_known, self.mask))

    def blend(self, z: np.ndarray) -> np.ndarray:
        """z (B, C, L) with its joins blended over `width` frames (blend_joins; None or 0: z unchanged)."""
        from .inpaint_joins import blend_joins  # inpaint_joins builds on this module

        return blend_joins(z, self.mask, self.width or 0)

    def blend_start(self, z: np.ndarray) -> np.ndarray:
        """An SDEdit start's clean motion z (B, C, L) (start_clean) with its joins blended over `width`
        frames against the mask and the guide together (start_mask): where a guided stretch meets the
        clip window, the window's side is blended toward it, as the generated side of a kept run is."""
        from .inpaint_joins import blend_joins

        return blend_joins(z, start_mask(self), self.width or 0)

    def fixed_frames(self) -> np.ndarray:
        """(B, L) bool: frames where any channel is fixed."""
        return self.mask.max(axis=1) > 0


def inpaint_x0(x0: np.ndarray, x_known: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The rule: mask * x_known + (1 - mask) * x0, all (B, C, L) (or any one shape); exact on the
    mask when it holds 0 and 1 (a selection, not arithmetic, so the fixed values come back bit for bit)."""
    x0 = np.asarray(x0, dtype=np.float64)
    return np.where(np.asarray(mask) > 0.5, np.asarray(x_known, dtype=np.float64), x0)


def start_clean(x_clip: np.ndarray, inpaint: Inpaint | None) -> np.ndarray:
    """The clean motion of an SDEdit start (B, C, L): x_known on the mask, else x_guide where the
    request's guide is 1, else the clip window x_clip (shared/DIFFUSION.md "Start")."""
    if inpaint is None:
        return x_clip
    if inpaint.guide is not None:
        x_clip = np.where(inpaint.guide > 0.5, inpaint.x_guide, np.asarray(x_clip, dtype=np.float64))
    return inpaint_x0(x_clip, inpaint.x_known, inpaint.mask)


def start_mask(inpaint: Inpaint) -> np.ndarray:
    """(B, C, L): what an SDEdit start holds to (x_known or x_guide) and blends the clip window
    against: the mask, and the guide where the request has one."""
    return inpaint.mask if inpaint.guide is None else np.maximum(inpaint.mask, inpaint.guide)


def frame_of(seconds: float, frame_time: float) -> int:
    """round(seconds / frame_time), halves up."""
    return round_half_up(seconds / frame_time)


def piece_frames(piece: tuple[float, float, float], frame_time: float) -> tuple[int, int, int]:
    """A kept piece (src_start, src_end, out_start) in seconds -> source frames a..b (inclusive) and
    its first output frame o."""
    s0, s1, o = piece
    return frame_of(s0, frame_time), frame_of(s1, frame_time), frame_of(o, frame_time)


def pieces_length(pieces, frame_time: float) -> int:
    """The fewest output frames that hold every piece: max(o + b - a + 1), 0 without pieces."""
    return max((o + b - a + 1 for a, b, o in (piece_frames(p, frame_time) for p in pieces)), default=0)


def _seconds(f: int, ft: float) -> str:
    return f"{f * ft:g} s"


def check_pieces(pieces, frame_time: float, source_frames: int, frames: int) -> list[tuple[int, int, int]]:
    """The pieces as frames (a, b, o), or UserError naming --keep and the piece when one lies
    outside the source, does not fit the output's `frames`, or overlaps another in the output."""
    out = []
    for p in pieces:
        a, b, o = piece_frames(p, frame_time)
        text = f"--keep {p[0]:g}:{p[1]:g}@{p[2]:g}"
        if a < 0 or o < 0 or b < a:
            raise UserError(f"{text}: expected 0 <= SRC_START <= SRC_END and OUT_START >= 0")
        if b >= source_frames:
            raise UserError(f"{text}: the source is {source_frames} frames ({_seconds(source_frames - 1, frame_time)} "
                            f"at most), the piece ends at frame {b}")
        if o + b - a >= frames:
            raise UserError(f"{text}: the piece ends at output frame {o + b - a}, but the output is {frames} frames "
                            f"({frames * frame_time:g} s); ask for a longer --seconds")
        for a2, b2, o2 in out:
            if o <= o2 + b2 - a2 and o2 <= o + b - a:
                raise UserError(f"{text}: overlaps another --keep piece in the output (frames {o2}..{o2 + b2 - a2})")
        out.append((a, b, o))
    return out


def keep_mask(source: np.ndarray, pieces, frame_time: float, frames: int,
              channels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x_known and mask (C, L = frames) of kept pieces of one source motion.

    source: normalized features (C, F_src) on the model's layout; pieces: (src_start, src_end,
    out_start) in seconds (source frames a = round(src_start / ft) .. b = round(src_end / ft)
    inclusive go to output frames o .. o + b - a); channels: the channel indices the pieces fix
    (joint_channels; None: all, the root's velocities included). Raises UserError as check_pieces."""
    source = np.asarray(source, dtype=np.float64)
    C, F = source.shape
    x_known, mask = np.zeros((C, frames)), np.zeros((C, frames))
    rows = np.arange(C) if channels is None else np.asarray(channels, dtype=np.int64)
    for a, b, o in check_pieces(pieces, frame_time, F, frames):
        x_known[rows, o:o + b - a + 1] = source[rows, a:b + 1]
        mask[rows, o:o + b - a + 1] = 1.0
    return x_known, mask


def keep_guide(source: np.ndarray, pieces, frame_time: float, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """x_guide and guide (C, L = frames) of kept pieces: the source's whole pose, every channel, on
    every output frame a piece maps (also the channels the piece does not fix), so that an SDEdit
    start begins the generated rest at the same moment of the source as the part kept beside it.
    Pieces as keep_mask (and refused as it refuses them)."""
    return keep_mask(source, pieces, frame_time, frames)


def context_guide(source: np.ndarray, pieces, frame_time: float, frames: int,
                  width: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x_guide and guide (C, L = frames) around kept pieces: each output frame f that no piece maps (and
    that lies within `width` frames of a piece, when a width is given) takes the source frame the
    nearest piece's own timing puts there (before a piece of source frames a..b at output o: source
    a - d with d = o - f; after it: b + d with d = f - (o + b - a)), on every channel, where the source
    has that frame; the earlier piece wins a tie. An SDEdit start then continues each piece as its
    source did instead of meeting it from another moment of the clip, and between two pieces it goes
    from one's continuation to the other's halfway (shared/DIFFUSION.md "Start"). width: frames,
    None (what a request uses) for no bound. Pieces as keep_mask (and refused as it refuses them)."""
    source = np.asarray(source, dtype=np.float64)
    C, S = source.shape
    x_guide, guide = np.zeros((C, frames)), np.zeros((C, frames))
    runs = sorted(check_pieces(pieces, frame_time, S, frames), key=lambda p: p[2])
    mapped = np.zeros(frames, dtype=bool)
    for a, b, o in runs:
        mapped[o:o + b - a + 1] = True
    for f in np.flatnonzero(~mapped):
        best = None  # (distance, source frame)
        for a, b, o in runs:
            d = o - f if f < o else f - (o + b - a)  # frames from the piece's nearer end
            s = a - d if f < o else b + d
            if (width is None or d <= width) and 0 <= s < S and (best is None or d < best[0]):
                best = (d, s)
        if best is not None:
            x_guide[:, f], guide[:, f] = source[:, best[1]], 1.0
    return x_guide, guide


def own_guide(x_known: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x_guide, guide) of a request whose every generated value starts from its own x_known there
    (combine_parts holds the meeting joints' values of A and B off the mask)."""
    return np.array(x_known, dtype=np.float64), (np.asarray(mask) <= 0.5).astype(np.float64)


def merge(first: tuple[np.ndarray, np.ndarray], second: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Two (x_known, mask) pairs of one shape as one; where both fix a value, the second's wins."""
    x1, m1 = first
    x2, m2 = second
    return np.where(m2 > 0.5, x2, x1), np.maximum(m1, m2)


def restore_fixed(z: np.ndarray, inpaint: Inpaint | None) -> np.ndarray:
    """After output smoothing: the fixed values put back, z = mask * x_known + (1 - mask) * z (B, C, L)."""
    return z if inpaint is None else inpaint_x0(z, inpaint.x_known, inpaint.mask)


def fixed_joints(mask: np.ndarray, spec) -> list[tuple[int, np.ndarray]]:
    """[(joint, frames (L,) bool)] of one motion's mask (C, L): for each joint with a rotation slice
    (root_rotation for the root), the frames on which all of that slice's channels are fixed."""
    out = []
    for s in spec.slices:
        if s.kind in ("rotation", "root_rotation"):
            on = mask[s.offset:s.offset + s.size].min(axis=0) > 0.5
            if on.any():
                out.append((int(s.joint), on))
    return out


def describe(mask: np.ndarray, spec, names: list[str], path: str | None = None) -> str:
    """One line saying what a request fixes: the kept pieces' mask (C, L) as frames and joints, and
    the path the root follows."""
    frames = int((mask.max(axis=0) > 0.5).sum())
    whole = int((mask.min(axis=0) > 0.5).sum())
    joints = [names[j] for j, on in fixed_joints(mask, spec)]
    parts = [f"{frames} of {mask.shape[1]} frames fixed ({whole} whole)"] if frames or path is None else []
    if joints and len(joints) < len(names):
        parts.append(f"joints {', '.join(joints[:8])}{' ...' if len(joints) > 8 else ''}")
    if path:
        parts.append(f"the root follows the path {path} on all {mask.shape[1]} frames")
    return "inpainting: " + "; ".join(parts)

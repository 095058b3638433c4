"""Foot locking of generated samples against the model folder's training clip (shared/FOOTLOCK.md).

The sample command locks its motions with this unless --no-foot-lock; trainer/evaluation/footlock_eval.py
measures it. The reference (feet and floors) is the folder's clip.bvh (manifest clip.bvh); without
it the feet are found in each motion itself.
"""
from __future__ import annotations

from pathlib import Path

from ..motion.bvh import read_bvh
from ..motion.footlock import LEASH, foot_lock
from ..motion.motion import Motion


def clip_reference(model_dir, manifest: dict) -> Motion | None:
    """The training clip of the model folder (manifest clip.bvh), or None when the folder has none."""
    name = manifest.get("clip", {}).get("bvh")
    path = Path(model_dir) / name if name else None
    return read_bvh(path) if path is not None and path.is_file() else None


def lock_samples(motions: list[Motion], reference: Motion | None, up_axis: int,
                 leash: float = LEASH) -> tuple[list[Motion], str]:
    """The motions with their feet locked and one line that says what was done (or, once, why not)."""
    out, reports = [], []
    for m in motions:
        locked, report = foot_lock(m, reference, up_axis, leash)
        out.append(locked)
        reports.append(report)
    done = [r for r in reports if r.applied]
    if not done:
        return out, f"{reports[0].message}; the motions are as generated" if reports else ""
    share = sum(r.planted for r in done) / len(done)
    return out, (f"foot locking: {done[0].legs} feet, planted on {100 * share:.0f}% of their frames "
                 f"({len(done)} of {len(motions)} motions; --no-foot-lock turns it off)")

"""Body parts for inpainting (shared/DIFFUSION.md "Conditioning by inpainting", "Body parts"): which
channels a set of named joints fixes, and one request that combines the picked part of one motion
with the rest of another. The same names as web/src/core/inpaint.ts.
"""
from __future__ import annotations

import numpy as np

from ..errors import UserError

ROOT_KINDS = ("root_height", "root_velocity", "yaw_rate", "root_rotation")
POSE_KINDS = ("root_rotation", "rotation", "position")  # a joint's own pose channels (no path, no contact)


def _slices(features) -> list[dict]:
    """The slices of a FeatureSpec or of a manifest's "features" as dicts."""
    slices = features["slices"] if isinstance(features, dict) else features.slices
    return [s if isinstance(s, dict) else vars(s) for s in slices]


def _parents(skeleton) -> list[int]:
    parents = skeleton["parents"] if isinstance(skeleton, dict) else skeleton.parents
    return [int(p) for p in parents]


def _names(skeleton) -> list[str]:
    return list(skeleton["names"] if isinstance(skeleton, dict) else skeleton.names)


def joint_indices(skeleton, names: list[str], option: str = "--joints") -> list[int]:
    """The joints' indices in file order; UserError naming the option and the first unknown name."""
    known = _names(skeleton)
    out = []
    for n in names:
        if n not in known:
            raise UserError(f"{option} {n}: no such joint in the model's skeleton (it has {', '.join(known[:6])}"
                            f"{', ...' if len(known) > 6 else ''})")
        out.append(known.index(n))
    return out


def subtree(parents: list[int], joints: list[int]) -> set[int]:
    """The joints and every descendant of them (parents precede children in file order)."""
    inside = set(joints)
    for j, p in enumerate(parents):
        if p in inside:
            inside.add(j)
    return inside


def _channels_of(features, joints: set[int], with_root: bool, kinds=None) -> np.ndarray:
    rows = []
    for s in _slices(features):
        if kinds is not None and s["kind"] not in kinds:
            continue
        root_slice = s["kind"] in ROOT_KINDS
        if (root_slice and with_root) or (not root_slice and s["joint"] in joints):
            rows += range(s["offset"], s["offset"] + s["size"])
    return np.array(sorted(rows), dtype=np.int64)


def joint_channels(features, skeleton, names: list[str]) -> np.ndarray:
    """Channel indices (sorted, int64) that fixing the named joints fixes: every slice whose joint
    lies in the union of their subtrees (rotations, positions, contacts), and the root's slices
    (root_height, root_velocity, yaw_rate, root_rotation) only when the root itself is named.
    features: a FeatureSpec or manifest["features"]; skeleton: a Skeleton or manifest["skeleton"]."""
    joints = joint_indices(skeleton, names)
    return _channels_of(features, subtree(_parents(skeleton), joints), 0 in joints)


def meeting_joints(skeleton, names: list[str]) -> list[int]:
    """Where a picked part meets the rest: the picked subtrees' top joints (named joints not inside
    another named joint's subtree) and their parents, sorted."""
    joints = joint_indices(skeleton, names)
    parents = _parents(skeleton)
    tops = [j for j in joints if not any(j != k and j in subtree(parents, [k]) for k in joints)]
    return sorted(set(tops) | {parents[j] for j in tops if parents[j] >= 0})


def meeting_channels(features, skeleton, names: list[str]) -> np.ndarray:
    """The pose channels (rotation, position; root_rotation for the root, never the root's path)
    of the meeting joints: left free when two motions' parts are combined."""
    meet = set(meeting_joints(skeleton, names))
    own = np.array(sorted(r for s in _slices(features) if s["kind"] in POSE_KINDS and s["joint"] in meet
                          for r in range(s["offset"], s["offset"] + s["size"])), dtype=np.int64)
    return own


def combine_parts(x_a: np.ndarray, x_b: np.ndarray, features, skeleton, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """x_known and mask (C, L) of "the named joints' part of A with the rest of B": A's values on
    joint_channels(names), B's on the others, every frame fixed except the meeting joints' pose
    channels (meeting_channels), which the network generates to harmonize the join. x_a, x_b:
    normalized features (C, L) of the two motions, of one length."""
    x_a, x_b = np.asarray(x_a, dtype=np.float64), np.asarray(x_b, dtype=np.float64)
    if x_a.shape != x_b.shape:
        raise UserError(f"combining parts needs two motions of one shape, got {x_a.shape} and {x_b.shape}")
    picked = joint_channels(features, skeleton, names)
    x_known = x_b.copy()
    x_known[picked] = x_a[picked]
    mask = np.ones_like(x_known)
    mask[meeting_channels(features, skeleton, names)] = 0.0
    return x_known, mask

"""Skeletons and motions as flat arrays, and the step between BVH channels and local transforms.

Conventions used across the whole project (Python and TypeScript alike):
- Joints are stored in BVH file order (depth-first), so a parent always comes before its child;
  `parents[0] == -1` is the root.
- Euler angles are in degrees, in the joint's own channel order: channels "Zrotation Xrotation
  Yrotation" mean R = Rz(a0) @ Rx(a1) @ Ry(a2) (intrinsic rotations, column vectors).
- A joint's local translation is its OFFSET, except for the axes it has position channels for,
  whose values replace the offset's (Blender's convention; three.js's BVHLoader adds the OFFSET
  to them instead, which differs only for joints with both position channels and a non-zero OFFSET).
- Quaternions are (w, x, y, z).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import rotations as rot

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass
class Skeleton:
    """A BVH hierarchy.

    names: (J,) joint names in file order.
    parents: (J,) parent index, -1 for the root.
    offsets: (J, 3) OFFSET of each joint, in the file's units.
    channels: per joint, its channel names in file order (canonical spelling, see CHANNEL_NAMES).
    end_sites: {joint index: (3,) End Site OFFSET} for joints that close with an End Site.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    channels: list[list[str]]
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @property
    def num_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    def channel_offsets(self) -> list[int]:
        """Column of each joint's first channel in the MOTION data."""
        out, k = [], 0
        for c in self.channels:
            out.append(k)
            k += len(c)
        return out

    def rotation_order(self, j: int) -> str:
        """The joint's rotation order as axis letters, e.g. "ZXY"; "" when it has no rotation channels."""
        return "".join(c[0] for c in self.channels[j] if c.endswith("rotation"))

    def position_axes(self, j: int) -> list[int]:
        """Axes (0=x, 1=y, 2=z) the joint has position channels for, in channel order."""
        return ["XYZ".index(c[0]) for c in self.channels[j] if c.endswith("position")]

    def end_site_list(self) -> tuple[np.ndarray, np.ndarray]:
        """End Sites as flat arrays: parents (E,) and offsets (E, 3), in joint order."""
        keys = sorted(self.end_sites)
        offs = np.array([self.end_sites[k] for k in keys], dtype=np.float64).reshape(-1, 3)
        return np.array(keys, dtype=np.int64), offs

    def rest_size(self) -> float:
        """Diagonal of the rest pose's bounding box (joints and End Sites), in file units; 1.0 for a
        skeleton whose rest pose is a single point (a lone ROOT)."""
        pos = rest_positions(self)
        size = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0)))
        return size if size > 1e-9 else 1.0

    def to_json(self) -> dict:
        ep, eo = self.end_site_list()
        return {
            "names": list(self.names),
            "parents": [int(p) for p in self.parents],
            "offsets": [[float(v) for v in o] for o in self.offsets],
            "channels": [list(c) for c in self.channels],
            "end_sites": [{"parent": int(p), "offset": [float(v) for v in o]} for p, o in zip(ep, eo)],
        }

    @staticmethod
    def from_json(d: dict) -> "Skeleton":
        return Skeleton(
            names=list(d["names"]),
            parents=np.array(d["parents"], dtype=np.int64),
            offsets=np.array(d["offsets"], dtype=np.float64).reshape(-1, 3),
            channels=[list(c) for c in d["channels"]],
            end_sites={int(e["parent"]): np.array(e["offset"], dtype=np.float64) for e in d["end_sites"]},
        )


@dataclass
class Motion:
    """A skeleton and its MOTION block.

    data: (F, C) channel values exactly as in the file (positions in file units, angles in degrees).
    frame_time: seconds per frame.
    """

    skeleton: Skeleton
    data: np.ndarray
    frame_time: float

    @property
    def num_frames(self) -> int:
        return int(self.data.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time


def rest_positions(skel: Skeleton) -> np.ndarray:
    """Global positions of joints then End Sites in the rest pose (offsets only), (J + E, 3)."""
    J = skel.num_joints
    pos = np.zeros((J, 3))
    for j in range(J):
        p = skel.parents[j]
        pos[j] = skel.offsets[j] + (pos[p] if p >= 0 else 0.0)
    ep, eo = skel.end_site_list()
    return np.concatenate([pos, pos[ep] + eo], axis=0) if len(ep) else pos


def local_transforms(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Local translations (F, J, 3) and local rotation matrices (F, J, 3, 3) from the channels."""
    skel, data = motion.skeleton, motion.data
    F, J = data.shape[0], skel.num_joints
    trans = np.broadcast_to(skel.offsets, (F, J, 3)).copy()
    rots = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    for j, start in enumerate(skel.channel_offsets()):
        chans = skel.channels[j]
        cols = data[:, start:start + len(chans)]
        rot_cols = [k for k, c in enumerate(chans) if c.endswith("rotation")]
        for k, c in enumerate(chans):
            if c.endswith("position"):
                trans[:, j, "XYZ".index(c[0])] = cols[:, k]
        if rot_cols:
            rots[:, j] = rot.euler_to_matrix(cols[:, rot_cols], skel.rotation_order(j))
    return trans, rots


def from_local_transforms(skel: Skeleton, trans: np.ndarray, rots: np.ndarray, frame_time: float) -> Motion:
    """Inverse of local_transforms: channel values with Euler angles continuous over time.

    trans: (F, J, 3); rots: (F, J, 3, 3). Axes without a position channel are not written (their
    value is the offset by construction).
    """
    F = rots.shape[0]
    data = np.zeros((F, skel.num_channels))
    for j, start in enumerate(skel.channel_offsets()):
        chans = skel.channels[j]
        order = skel.rotation_order(j)
        eul = rot.matrix_to_euler_continuous(rots[:, j], order) if order else None
        r = 0
        for k, c in enumerate(chans):
            if c.endswith("position"):
                data[:, start + k] = trans[:, j, "XYZ".index(c[0])]
            else:
                data[:, start + k] = eul[:, r]
                r += 1
    return Motion(skeleton=skel, data=data, frame_time=frame_time)

"""Motion features the model sees, shape (C, T), and their lossless decoding.

The layout is a list of named slices, written once into the manifest (see
shared/manifest.schema.json and shared/FEATURES.md); the web app reads it from there.

Slice kinds, in this order:
- root_height (1): the root's coordinate along the up axis, file units.
- root_velocity (2): the root's planar displacement from frame t to t+1, file units per frame,
  as (side, forward) components. root_encoding "heading": in the root's heading frame at t;
  "world": in world axes (side = the world axis up x forward0, forward = forward0).
- yaw_rate (1, "heading" only): heading change from t to t+1, radians per frame, in [-pi, pi].
- root_rotation (R): "heading": the root's rotation with its heading removed (tilt);
  "world": the root's global rotation. Present even for a root without rotation channels.
- rotation (R each): local rotation of every other joint that has rotation channels.
- position (3 each): local translation (file units) of each non-root joint whose position channels
  change by more than STATIC_TOLERANCE x rest size over the clip; the others are "static": dropped,
  and restored on decode from spec.static_positions (the middle of their range).
- contact (1 each, optional): 1 when a ground joint is on the ground and nearly still, else 0. A
  ground joint is a leaf joint (no child JOINT) whose lowest point over the clip comes within
  c = contact_threshold (CONTACT_FRACTION x rest size) of the ground; it is in contact at frame t
  when it is within c / 4 of its own lowest height and its speed (central differences) is at
  most 2 c per second.
R is 6 for "6d", 4 for "quaternion" (w, x, y, z), 3 for "euler" (radians, continuous in time, in
the joint's channel order; ZXY for a root without rotation channels).
The last frame's root_velocity and yaw_rate repeat the previous frame's; decoding ignores them.

Heading: theta = atan2(w . side, w . forward0) where w = R_root @ heading_axis, forward0 is +Z
for a Y-up skeleton and +Y for a Z-up one, side = up x forward0. R_up(theta) turns forward0
toward side. Frame 0's root position and heading are returned by encode as the "start" state.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from . import rotations as rot
from .fk import end_site_positions, fk
from .motion import Motion, Skeleton, local_transforms

REPRESENTATION_SIZE = {"6d": 6, "quaternion": 4, "euler": 3}
ROOT_ENCODINGS = ("heading", "world")
FORWARD0 = {1: np.array([0.0, 0.0, 1.0]), 2: np.array([0.0, 1.0, 0.0])}
STATIC_TOLERANCE = 1e-6   # position channels varying at most this x rest size are static
CONTACT_FRACTION = 0.08   # contact_threshold = this x rest size


@dataclass
class Slice:
    name: str
    kind: str
    offset: int
    size: int
    joint: int | None = None


@dataclass
class FeatureSpec:
    """Everything needed to encode a clip's motion into features and back.

    up_axis: 1 for Y-up, 2 for Z-up. heading_axis: (3,) the root's local axis (a unit coordinate
    axis) that stays most horizontal over the clip; its projection on the ground gives the heading.
    static_positions: [[joint, axis, value], ...] position channels of non-root joints that vary by
    at most STATIC_TOLERANCE x rest size; value (file units) is the middle of their range.
    ground_height: lowest joint or End Site coordinate along up over the clip, file units.
    contact_threshold: c of the contact rule, file units (0 when the layout has no contacts).
    """

    representation: str
    root_encoding: str
    up_axis: int
    heading_axis: list[float]
    slices: list[Slice]
    static_positions: list[list[float]] = field(default_factory=list)
    ground_height: float = 0.0
    contact_threshold: float = 0.0

    @property
    def num_channels(self) -> int:
        return sum(s.size for s in self.slices)

    def slice(self, kind: str, joint: int | None = None) -> Slice | None:
        for s in self.slices:
            if s.kind == kind and (joint is None or s.joint == joint):
                return s
        return None

    def of_kind(self, kind: str) -> list[Slice]:
        return [s for s in self.slices if s.kind == kind]

    def to_json(self) -> dict:
        d = asdict(self)
        d["num_channels"] = self.num_channels
        return d

    @staticmethod
    def from_json(d: dict) -> "FeatureSpec":
        d = dict(d)
        d.pop("num_channels", None)
        d["slices"] = [Slice(**s) for s in d["slices"]]
        return FeatureSpec(**d)


def detect_up_axis(motion: Motion) -> int:
    """1 (Y-up) unless the posed body is clearly taller along Z than along Y and its lowest point
    stays steadier along Z than along Y over the motion (feet on a Z-up ground).

    The posed extent is used, not the rest offsets: files whose every joint has position channels
    (Truebones) carry rest offsets that do not show the real pose."""
    trans, rots = local_transforms(motion)
    pos, _ = fk(motion.skeleton.parents, trans, rots)
    ext = (pos.max(axis=1) - pos.min(axis=1)).mean(axis=0)  # mean per-frame extent, (3,)
    low = pos.min(axis=1)  # (F, 3)
    steady_z = low[:, 2].std() < 0.5 * low[:, 1].std() + 1e-9
    return 2 if (ext[2] > 1.2 * ext[1] and steady_z) else 1


def up_rotation(up_axis: int, theta: np.ndarray) -> np.ndarray:
    """Rotation by theta radians about the up axis, (...,) -> (..., 3, 3)."""
    return rot.axis_angle_matrix(up_axis, theta)


def _side(up_axis: int) -> np.ndarray:
    up = np.eye(3)[up_axis]
    return np.cross(up, FORWARD0[up_axis])


def heading_angle(R_root: np.ndarray, heading_axis: np.ndarray, up_axis: int) -> np.ndarray:
    """(..., 3, 3) -> (...,) heading in radians (0 = facing forward0)."""
    w = R_root @ np.asarray(heading_axis, dtype=np.float64)
    return np.arctan2(w @ _side(up_axis), w @ FORWARD0[up_axis])


def _encode_rot(R: np.ndarray, representation: str, order: str) -> np.ndarray:
    """(T, 3, 3) -> (T, R) continuous in time."""
    if representation == "6d":
        return rot.matrix_to_6d(R)
    if representation == "quaternion":
        return rot.quat_continuous(rot.matrix_to_quat(R))
    return np.radians(rot.matrix_to_euler_continuous(R, order or "ZXY"))


def _decode_rot(x: np.ndarray, representation: str, order: str) -> np.ndarray:
    """(T, R) -> (T, 3, 3)."""
    if representation == "6d":
        return rot.sixd_to_matrix(x)
    if representation == "quaternion":
        return rot.quat_to_matrix(x)
    return rot.euler_to_matrix(np.degrees(x), order or "ZXY")


def make_spec(motion: Motion, representation: str = "6d", root_encoding: str = "heading",
              up_axis: int | None = None, contacts: bool = False) -> FeatureSpec:
    """Choose the feature layout for one clip."""
    if representation not in REPRESENTATION_SIZE:
        raise ValueError(f"representation must be one of {sorted(REPRESENTATION_SIZE)}, got {representation!r}")
    if root_encoding not in ROOT_ENCODINGS:
        raise ValueError(f"root_encoding must be one of {ROOT_ENCODINGS}, got {root_encoding!r}")
    skel = motion.skeleton
    up = detect_up_axis(motion) if up_axis is None else up_axis
    trans, rots = local_transforms(motion)
    # The root axis that stays most horizontal gives a well-defined heading.
    tilt = np.abs(rots[:, 0, up, :]).mean(axis=0)  # |(R e_k) . up| per local axis k
    heading_axis = np.eye(3)[int(np.argmin(tilt))]
    R = REPRESENTATION_SIZE[representation]
    slices: list[Slice] = []

    def add(name: str, kind: str, size: int, joint: int | None = None) -> None:
        off = slices[-1].offset + slices[-1].size if slices else 0
        slices.append(Slice(name, kind, off, size, joint))

    add("root_height", "root_height", 1, 0)
    add("root_velocity", "root_velocity", 2, 0)
    if root_encoding == "heading":
        add("yaw_rate", "yaw_rate", 1, 0)
    add("root_rotation", "root_rotation", R, 0)
    for j in range(1, skel.num_joints):
        if skel.rotation_order(j):
            add(f"rotation:{skel.names[j]}", "rotation", R, j)
    static: list[list[float]] = []
    size = skel.rest_size()
    for j in range(1, skel.num_joints):
        axes = skel.position_axes(j)
        if not axes:
            continue
        vals = trans[:, j, axes]
        lo, hi = vals.min(axis=0), vals.max(axis=0)
        if np.all(hi - lo <= STATIC_TOLERANCE * size):
            static += [[j, a, float(0.5 * (lo[k] + hi[k]))] for k, a in enumerate(axes)]
        else:
            add(f"position:{skel.names[j]}", "position", 3, j)
    pos, glob = fk(skel.parents, trans, rots)
    allpos = np.concatenate([pos, end_site_positions(skel, pos, glob)], axis=1)
    ground = float(allpos[..., up].min())
    threshold = 0.0
    if contacts:
        threshold = CONTACT_FRACTION * size
        for j in contact_joints(skel):
            if pos[:, j, up].min() - ground <= threshold:
                add(f"contact:{skel.names[j]}", "contact", 1, j)
    return FeatureSpec(representation, root_encoding, int(up), heading_axis.tolist(), slices,
                       static, ground, threshold)


def contact_joints(skel: Skeleton) -> list[int]:
    """Candidate contact joints: non-root joints with no child joint (the ends of limbs). make_spec
    keeps those that come near the ground."""
    has_child = set(int(p) for p in skel.parents if p >= 0)
    return [j for j in range(1, skel.num_joints) if j not in has_child]


def encode(motion: Motion, spec: FeatureSpec) -> tuple[np.ndarray, dict]:
    """Features (C, T) float64, and the start state {"position": (3,), "yaw": float} that decode
    needs to put the motion back where it was: frame 0's root translation (file units) and
    heading (radians; 0 for root_encoding "world")."""
    skel = motion.skeleton
    trans, rots = local_transforms(motion)
    T = trans.shape[0]
    up = spec.up_axis
    side, fwd = _side(up), FORWARD0[up]
    x = np.zeros((spec.num_channels, T))
    p = trans[:, 0]
    R0 = rots[:, 0]
    d = np.diff(p, axis=0)
    if spec.root_encoding == "heading":
        theta = heading_angle(R0, np.array(spec.heading_axis), up)
        yaw_rate = np.angle(np.exp(1j * np.diff(theta)))
        Rinv = up_rotation(up, -theta)
        d = np.einsum("tab,tb->ta", Rinv[:-1], d)
        root_rot = Rinv @ R0
        start_yaw = float(theta[0])
    else:
        yaw_rate = None
        root_rot = R0
        start_yaw = 0.0
    vel = np.stack([d @ side, d @ fwd], axis=0)  # (2, T-1)
    contact = _contacts(motion, spec) if spec.of_kind("contact") else {}
    for s in spec.slices:
        sl = slice(s.offset, s.offset + s.size)
        if s.kind == "root_height":
            x[sl] = p[:, up][None]
        elif s.kind == "root_velocity":
            x[sl, :-1] = vel
            x[sl, -1] = vel[:, -1] if T > 1 else 0.0
        elif s.kind == "yaw_rate":
            x[sl, :-1] = yaw_rate[None]
            x[sl, -1] = yaw_rate[-1] if T > 1 else 0.0
        elif s.kind == "root_rotation":
            x[sl] = _encode_rot(root_rot, spec.representation, skel.rotation_order(0)).T
        elif s.kind == "rotation":
            x[sl] = _encode_rot(rots[:, s.joint], spec.representation, skel.rotation_order(s.joint)).T
        elif s.kind == "position":
            x[sl] = trans[:, s.joint].T
        elif s.kind == "contact":
            x[sl] = contact[s.joint][None]
    return x, {"position": p[0].tolist(), "yaw": start_yaw}


def _contacts(motion: Motion, spec: FeatureSpec) -> dict[int, np.ndarray]:
    """{joint: (T,) 0/1} for the spec's contact slices (rule in the module docstring)."""
    trans, rots = local_transforms(motion)
    pos, _ = fk(motion.skeleton.parents, trans, rots)
    c = spec.contact_threshold
    out = {}
    for s in spec.of_kind("contact"):
        p = pos[:, s.joint]
        h = p[:, spec.up_axis]
        vel = np.gradient(p, axis=0) if len(p) > 1 else np.zeros_like(p)
        speed = np.linalg.norm(vel, axis=-1) / motion.frame_time
        out[s.joint] = ((h - h.min() <= 0.25 * c) & (speed <= 2.0 * c)).astype(np.float64)
    return out


def decode(x: np.ndarray, spec: FeatureSpec, skel: Skeleton, start: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Features (C, T) -> local translations (T, J, 3) and rotations (T, J, 3, 3).

    start: {"position": (3,), "yaw": radians} of frame 0; default: origin, yaw 0. Only the planar
    part of start["position"] is used; the height comes from the features.
    """
    x = np.asarray(x, dtype=np.float64)
    C, T = x.shape
    if C != spec.num_channels:
        raise ValueError(f"features have {C} channels, the layout has {spec.num_channels}")
    J = skel.num_joints
    up = spec.up_axis
    side, fwd = _side(up), FORWARD0[up]
    start = start or {"position": [0.0, 0.0, 0.0], "yaw": 0.0}
    trans = np.broadcast_to(skel.offsets, (T, J, 3)).copy()
    rots = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    for j, a, v in spec.static_positions:
        trans[:, int(j), int(a)] = v

    def get(kind: str, joint: int | None = None) -> np.ndarray:
        s = spec.slice(kind, joint)
        return x[s.offset:s.offset + s.size]

    vel = get("root_velocity")[:, :-1]  # (2, T-1)
    d = np.outer(vel[0], side) + np.outer(vel[1], fwd)  # (T-1, 3)
    root_rot = _decode_rot(get("root_rotation").T, spec.representation, skel.rotation_order(0))
    if spec.root_encoding == "heading":
        theta = start["yaw"] + np.concatenate([[0.0], np.cumsum(get("yaw_rate")[0, :-1])])
        Ryaw = up_rotation(up, theta)
        d = np.einsum("tab,tb->ta", Ryaw[:-1], d)
        root_rot = Ryaw @ root_rot
    planar = np.asarray(start["position"], dtype=np.float64).copy()
    planar[up] = 0.0
    p = planar + np.concatenate([np.zeros((1, 3)), np.cumsum(d, axis=0)], axis=0)
    p[:, up] = get("root_height")[0]
    trans[:, 0] = p
    rots[:, 0] = root_rot
    for s in spec.slices:
        if s.kind == "rotation":
            rots[:, s.joint] = _decode_rot(x[s.offset:s.offset + s.size].T, spec.representation,
                                           skel.rotation_order(s.joint))
        elif s.kind == "position":
            trans[:, s.joint] = x[s.offset:s.offset + s.size].T
    return trans, rots

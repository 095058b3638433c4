"""Golden vectors of foot locking for the web side: shared/vectors/footlock.json.

A small synthetic creature (trainer/motion/contacts.py and footlock.py must handle legs of two to
five segments): a two-segment leg with two toes on one foot, a three-segment leg whose foot joint
is its ankle, a zig-zag five-joint leg, and an arm and a head that never reach the ground. The reference clip steps in
place (each foot still while down); the motion to lock walks off with the same steps, so its
planted feet slide. The file holds both clips' channels, the feet found, the planted frames and
hold offsets per leg, the locked points (joints then End Sites) and the legs' local rotations
(6D), a few FABRIK and swing cases, the three cases that leave a motion unchanged, and the same
creature turned Z-up (z_up: its skeleton, both clips and the walk locked with up axis 2, which is
the Y-up lock turned the same way).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_json
from ..motion.contacts import find_feet, planted_frames
from ..motion.fk import motion_positions
from ..motion.footlock import LEASH, blend_frames, foot_lock, hold_offsets
from ..motion.ik import fabrik, swing
from ..motion.motion import Motion, Skeleton, local_transforms
from ..motion.rotations import matrix_to_6d, matrix_to_euler_continuous

FRAMES, FPS, CYCLE = 30, 30.0, 18
Z_UP = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])  # a rotation: Y up to Z up, +Z forward to +Y
ROT = ["Zrotation", "Xrotation", "Yrotation"]


def _r(a) -> list:
    """Round to 10 significant digits (the web side's tolerance is 1e-6)."""
    return np.vectorize(lambda v: float(f"{v:.10g}"))(np.asarray(a, dtype=np.float64)).tolist()


def creature() -> Skeleton:
    """Root, Spine, Head, Arm-Hand, a 2-segment leg L whose ankle carries two 2-joint toes (one
    foot with two tips), a 3-segment leg R (ankle + toe) and a 5-joint leg M; units about
    centimetres, Y up, feet reaching y = -45 to -46."""
    joints = [  # name, parent name, offset, in depth-first (file) order
        ("Root", None, (0, 0, 0)), ("Spine", "Root", (0, 10, 0)), ("Head", "Spine", (0, 10, 0)),
        ("Arm", "Spine", (8, 0, 0)), ("Hand", "Arm", (8, 0, 0)),
        ("LHip", "Root", (5, 0, 0)), ("LKnee", "LHip", (0, -21.5, 0)), ("LAnkle", "LKnee", (0, -21.5, 0)),
        ("LToeA", "LAnkle", (1, -2.5, 2)), ("LToeA2", "LToeA", (0, 0, 2)),
        ("LToeB", "LAnkle", (-1, -2.5, 2)), ("LToeB2", "LToeB", (0, 0, 2)),
        ("RHip", "Root", (-5, 0, 0)), ("RKnee", "RHip", (0, -21.5, 0)), ("RAnkle", "RKnee", (0, -20.5, 0)),
        ("RToe", "RAnkle", (0, -2, 5)),
        ("MHip", "Root", (0, 0, -6)), ("M1", "MHip", (0, -10.75, 2)), ("M2", "M1", (0, -10.75, -2)),
        ("M3", "M2", (0, -10.75, 2)), ("M4", "M3", (0, -10.75, -2)),
    ]
    names = [n for n, _, _ in joints]
    ends = {"Head": [0, 5, 0], "Hand": [3, 0, 0], "LToeA2": [0, 0, 1], "LToeB2": [0, 0, 1], "RToe": [0, -1, 3],
            "M4": [0, -3, 0]}
    return Skeleton(names=names, parents=np.array([names.index(p) if p else -1 for _, p, _ in joints]),
                    offsets=np.array([o for _, _, o in joints], dtype=np.float64),
                    channels=[["Xposition", "Yposition", "Zposition"] + ROT] + [list(ROT)] * (len(joints) - 1),
                    end_sites={names.index(k): np.array(v, dtype=np.float64) for k, v in ends.items()})


def creature_motion(walk: bool, frames: int = FRAMES, up_shift: float = 0.0) -> Motion:
    """The stepping reference (walk False: root still, feet still while down) or the walk that
    slides them (walk True: the root moves 9 units a second forward, the legs sway); up_shift
    lifts the whole motion (a flying clip)."""
    skel = creature()
    t = np.arange(frames)
    data = np.zeros((frames, skel.num_channels))
    start = skel.channel_offsets()
    data[:, 1] = up_shift + (0.3 * np.sin(2 * np.pi * t / CYCLE) if walk else 0.0)
    if walk:
        data[:, 2] = 9.0 * t / FPS
        data[:, 3] = 3.0 * np.sin(2 * np.pi * t / (2 * CYCLE))  # a little roll of the body
    phases = {"L": 0.0, "R": np.pi, "M": np.pi / 2}
    for leg, phase in phases.items():
        s = np.sin(2 * np.pi * t / CYCLE + phase)
        lift = np.maximum(s, 0.0) ** 2
        sway = 4.0 * np.sin(2 * np.pi * t / CYCLE + phase + 1.0) if walk else 0.0
        names = {"L": ["LHip", "LKnee", "LAnkle"], "R": ["RHip", "RKnee", "RAnkle"], "M": ["MHip", "M1", "M2"]}[leg]
        for name, amp in zip(names, (-30.0, 60.0, -30.0)):
            j = skel.names.index(name)
            data[:, start[j] + 1] = amp * lift + (sway if name == names[0] else 0.0)
    data[:, start[skel.names.index("Arm")]] = 40.0 * np.sin(2 * np.pi * t / CYCLE)
    return Motion(skeleton=skel, data=data, frame_time=1.0 / FPS)


def turned_z_up(motion: Motion) -> Motion:
    """The motion turned by Z_UP (Y-up to Z-up, forward0 +Z to +Y): offsets and End Sites turned,
    the root's position channels turned, every local rotation conjugated (Z_UP R Z_UP^T), so that
    every joint and End Site is at Z_UP times where it was."""
    skel = motion.skeleton
    turned = Skeleton(names=list(skel.names), parents=skel.parents.copy(), offsets=skel.offsets @ Z_UP.T,
                      channels=[list(c) for c in skel.channels],
                      end_sites={j: Z_UP @ e for j, e in skel.end_sites.items()})
    _, rots = local_transforms(motion)
    data = motion.data.copy()
    for j, start in enumerate(skel.channel_offsets()):
        chans = skel.channels[j]
        pos = [start + k for k, c in enumerate(chans) if c.endswith("position")]
        if pos:
            axes = ["XYZ".index(chans[k - start][0]) for k in pos]
            xyz = np.zeros((motion.num_frames, 3))
            xyz[:, axes] = motion.data[:, pos]
            data[:, pos] = (xyz @ Z_UP.T)[:, axes]
        cols = [start + k for k, c in enumerate(chans) if c.endswith("rotation")]
        if cols:
            data[:, cols] = matrix_to_euler_continuous(Z_UP @ rots[:, j] @ Z_UP.T, skel.rotation_order(j))
    return Motion(skeleton=turned, data=data, frame_time=motion.frame_time)


def _fabrik_cases() -> list[dict]:
    cases = []
    rng = np.random.default_rng(3)
    for n, reach in [(3, 0.6), (3, 1.4), (4, 0.8), (6, 0.5), (6, 1.2)]:
        Q = np.cumsum(rng.normal(size=(n, 3)), axis=0)
        L = np.linalg.norm(np.diff(Q, axis=0), axis=-1)
        direction = rng.normal(size=3)
        target = Q[0] + reach * L.sum() * direction / np.linalg.norm(direction)
        cases.append({"Q": _r(Q), "lengths": _r(L), "target": _r(target),
                      "solved": _r(fabrik(Q[None], L[None], target[None])[0])})
    return cases


def _swing_cases() -> list[dict]:
    pairs = [([1, 0, 0], [0, 1, 0]), ([0.3, -2, 0.5], [1, 1, 1]), ([0, 0, 2], [0, 0, -3]), ([1, 2, 3], [1, 2, 3]),
             ([0, 0, 0], [1, 0, 0])]
    return [{"a": a, "b": b, "R": _r(swing(np.array([a], float), np.array([b], float))[0])} for a, b in pairs]


def footlock_vectors() -> dict:
    ref, walk = creature_motion(False), creature_motion(True)
    skel = ref.skeleton
    feet, _ = find_feet(skel, motion_positions(ref), 1, ref.fps)
    pts = motion_positions(walk)
    masks = planted_frames(pts, feet, walk.fps)
    holds = [hold_offsets(pts[:, leg.points], m, blend_frames(walk.fps), LEASH * feet.threshold)
             for leg, m in zip(feet.legs, masks)]
    locked, report = foot_lock(walk, ref)
    _, rots = local_transforms(locked)
    chain = sorted({j for leg in feet.legs for j in leg.chain})
    bad = {
        "sliding_reference": foot_lock(walk, walk)[1].message,
        "folded_reference": foot_lock(walk, folded_reference())[1].message,
        "never_planted": foot_lock(creature_motion(True, up_shift=30.0), ref)[1].message,
    }
    ref_z, walk_z = turned_z_up(ref), turned_z_up(walk)
    locked_z, report_z = foot_lock(walk_z, ref_z, up_axis=2)
    return {
        "skeleton": skel.to_json(), "frame_time": walk.frame_time, "leash": LEASH,
        "reference": _r(ref.data), "motion": _r(walk.data),
        "feet": {**feet.to_json(), "threshold": _r(feet.threshold), "legs": [
            {"chain": l.chain, "points": l.points, "floors": _r(l.floors)} for l in feet.legs]},
        "blend_frames": blend_frames(walk.fps),
        "planted": [m.astype(int).tolist() for m in masks],
        "offsets": [_r(o) for o, _ in holds], "weights": [_r(w) for _, w in holds],
        "report": {"applied": report.applied, "message": report.message, "legs": report.legs,
                   "planted": _r(report.planted), "reach_error": _r(report.reach_error)},
        "locked_points": _r(motion_positions(locked)), "chain_joints": chain,
        "locked_rotations_6d": _r(matrix_to_6d(rots[:, chain])),
        "fabrik": _fabrik_cases(), "swing": _swing_cases(), "unchanged": bad,
        "z_up": {"skeleton": ref_z.skeleton.to_json(), "reference": _r(ref_z.data), "motion": _r(walk_z.data),
                 "report": {"applied": report_z.applied, "message": report_z.message},
                 "locked_points": _r(motion_positions(locked_z))},
    }


def folded_reference() -> Motion:
    """The reference with every leg folded up under the body, so that no limb end reaches the
    ground (its lowest points are knees)."""
    m = creature_motion(False)
    skel = m.skeleton
    start = skel.channel_offsets()
    for name in ("LHip", "RHip", "MHip", "LAnkle", "RAnkle", "M2"):
        m.data[:, start[skel.names.index(name)] + 1] = 0.0
    for name in ("LKnee", "RKnee", "M1"):
        m.data[:, start[skel.names.index(name)] + 1] = 170.0
    return m


def write(out_dir: Path) -> list[Path]:
    path = Path(out_dir) / "footlock.json"
    atomic_write_json(path, footlock_vectors(), indent=None)
    return [path]

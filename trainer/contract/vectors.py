"""Golden test vectors in shared/vectors/: Python writes them, pytest and vitest both assert on them.

`python -m trainer vectors` rewrites them; tests/python/test_vectors.py fails when the committed
files differ from what the code writes now (so a change on one side that the other side has
not followed shows up in both test suites).

Files: rotations.json (Euler/matrix/quaternion/6D for every order), fk.json (a small skeleton's
FK), features.json (a short synthetic clip: its layout, features, decoded local pose, FK and the
BVH the writer makes), footlock.json (trainer/contract/vectors_footlock.py), takes.json
(trainer/contract/vectors_takes.py), and the sampler's (trainer/contract/vectors_sampler.py) when present.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..motion import rotations as rot
from ..motion.bvh import parse_bvh, write_bvh
from ..motion.features import decode, encode, make_spec
from ..motion.fk import end_site_positions, fk, motion_positions
from ..io_utils import atomic_write_json
from ..motion.motion import Motion, Skeleton, from_local_transforms, local_transforms

VECTORS_DIR = Path(__file__).resolve().parents[2] / "shared" / "vectors"
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def _r(a) -> list:
    """Round to 12 significant digits so the files stay stable and readable."""
    return np.vectorize(lambda v: float(f"{v:.12g}"))(np.asarray(a, dtype=np.float64)).tolist()


def rotation_vectors() -> dict:
    rng = np.random.default_rng(0)
    angles = rng.uniform(-180, 180, size=(6, 3))
    angles[:, 1] = rng.uniform(-89, 89, size=6)
    angles[0] = [10.0, 89.9, -30.0]  # near gimbal lock
    out = {"convention": "degrees; R = R_axis(order[0]) @ R_axis(order[1]) @ R_axis(order[2]); "
                         "quaternion (w, x, y, z) with w >= 0; 6D = column 0 then column 1",
           "cases": []}
    for order in ORDERS:
        R = rot.euler_to_matrix(angles, order)
        out["cases"].append({
            "order": order,
            "euler": _r(angles),
            "matrix": _r(R),
            "quaternion": _r(rot.matrix_to_quat(R)),
            "sixd": _r(rot.matrix_to_6d(R)),
            "euler_back": _r(rot.matrix_to_euler(R, order)),
        })
    return out


def small_skeleton() -> Skeleton:
    """A root, a 3-joint chain with an End Site, a branch with a leaf JOINT and no End Site."""
    return Skeleton(
        names=["Root", "Spine", "Neck:1", "Head", "Tail"],
        parents=np.array([-1, 0, 1, 2, 0]),
        offsets=np.array([[0, 0, 0], [0, 10, 0], [0, 8, 1], [0, 5, 0], [0, -2, -6]], dtype=np.float64),
        channels=[["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
                  ["Zrotation", "Xrotation", "Yrotation"],
                  ["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"],
                  ["Yrotation", "Xrotation", "Zrotation"],
                  ["Zrotation", "Yrotation", "Xrotation"]],
        end_sites={3: np.array([0.0, 4.0, 0.5])},
    )


def small_motion(frames: int = 12) -> Motion:
    """A short deterministic clip on small_skeleton(): walking forward while turning."""
    skel = small_skeleton()
    t = np.arange(frames) / 30.0
    data = np.zeros((frames, skel.num_channels))
    data[:, 0] = 3.0 * np.sin(t)               # root x
    data[:, 1] = 20.0 + np.sin(6 * t)          # root y (height)
    data[:, 2] = 25.0 * t                      # root z (forward)
    data[:, 3] = 5.0 * np.sin(4 * t)           # root Z
    data[:, 4] = 3.0 * np.cos(4 * t)           # root X
    data[:, 5] = 90.0 * t + 170.0              # root Y: heading crosses 180 degrees
    data[:, 6:9] = np.stack([10 * np.sin(5 * t), 20 * np.cos(3 * t), 5 * t], -1)
    data[:, 9] = 0.5 * np.sin(7 * t)           # Neck:1 animated x position
    data[:, 10] = 8.0                          # Neck:1 y position constant: dropped, restored
    data[:, 11] = 1.0                          # Neck:1 z position constant
    data[:, 12:15] = np.stack([30 * np.sin(2 * t), -40 * t, 15.0 + 0 * t], -1)
    data[:, 15:18] = np.stack([-20 * t, 45 * np.sin(3 * t), 10 * np.cos(t)], -1)
    data[:, 18:21] = np.stack([5 * t, -5 * t, 60 * np.sin(2 * t)], -1)
    return Motion(skeleton=skel, data=data, frame_time=1 / 30)


def fk_vectors() -> dict:
    m = small_motion(4)
    trans, rots = local_transforms(m)
    pos, glob = fk(m.skeleton.parents, trans, rots)
    return {
        "skeleton": m.skeleton.to_json(),
        "trans": _r(trans),
        "rots": _r(rots),
        "positions": _r(pos),
        "global_rotations": _r(glob),
        "end_site_positions": _r(end_site_positions(m.skeleton, pos, glob)),
    }


def feature_vectors() -> dict:
    m = small_motion()
    out = {"skeleton": m.skeleton.to_json(), "frame_time": m.frame_time, "cases": []}
    for representation, root_encoding in [("6d", "heading"), ("quaternion", "heading"), ("euler", "world")]:
        spec = make_spec(m, representation, root_encoding, up_axis=1)
        x, start = encode(m, spec)
        trans, rots = decode(x, spec, m.skeleton, start)
        trans0, rots0 = decode(x, spec, m.skeleton)  # default start: origin, yaw 0
        pos0, _ = fk(m.skeleton.parents, trans0, rots0)
        written = write_bvh(from_local_transforms(m.skeleton, trans0, rots0, m.frame_time))
        out["cases"].append({
            "representation": representation,
            "root_encoding": root_encoding,
            "features": spec.to_json(),
            "x": _r(x),
            "start": {"position": _r(start["position"]), "yaw": float(f"{start['yaw']:.12g}")},
            "decoded_trans": _r(trans),
            "decoded_rots": _r(rots),
            "fk_positions": _r(motion_positions(m)),
            "decoded_origin_trans": _r(trans0),
            "decoded_origin_rots": _r(rots0),
            "decoded_origin_positions": _r(pos0),
            "bvh": written,
            "bvh_positions": _r(motion_positions(parse_bvh(written, "vectors"))),
        })
    return out


def smoothing_vectors() -> dict:
    """trainer/learn/smoothing.py on a short random signal, edge and circular, a few sigmas; the
    sigma smoothing_for reads from a sampling object with and without a table per variety."""
    from ..learn.smoothing import gaussian_weights, smooth_time, smoothing_for

    z = np.random.default_rng(1).normal(size=(2, 3, 9))
    cases = []
    for sigma in (0.5, 1.0, 2.5):
        cases.append({"sigma": sigma, "weights": _r(gaussian_weights(sigma)),
                      "edge": _r(smooth_time(z, sigma)), "circular": _r(smooth_time(z, sigma, circular=True))})
    table = [[0.5, 0.0], [0.9, 1.0], [0.97, 1.5], [1.0, 3.0]]
    by_variety = [{"sampling": sampling, "variety": v, "sigma": smoothing_for(sampling, v)}
                  for sampling in ({"smoothing": 1.5, "smoothing_by_variety": table}, {"smoothing": 2.0}, {})
                  for v in (0.0, 0.5, 0.7, 0.93, 0.97, 0.985, 1.0)]
    return {"z": _r(z), "shape": list(z.shape), "cases": cases, "smoothing_for": by_variety}


def write_all(out_dir: Path = VECTORS_DIR, sampler: bool = True) -> list[Path]:
    """Write every vector file into out_dir; returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for name, make in [("rotations.json", rotation_vectors), ("fk.json", fk_vectors),
                       ("features.json", feature_vectors), ("smoothing.json", smoothing_vectors)]:
        atomic_write_json(out_dir / name, make(), indent=None)
        files.append(out_dir / name)
    from . import vectors_footlock

    files += vectors_footlock.write(out_dir)
    from . import vectors_takes

    files += vectors_takes.write(out_dir)
    if sampler:
        from . import vectors_sampler

        files += list(vectors_sampler.write(out_dir) or [])
    return files


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=str(VECTORS_DIR), help="folder to write into (default: shared/vectors)")


def run(args: argparse.Namespace) -> int:
    for f in write_all(Path(args.out)):
        print(f"wrote {f}")
    return 0

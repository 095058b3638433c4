"""Check an edited motion downloaded from the app against the source it kept pieces of, with the
trainer's BVH reader and FK. Prints one JSON object of errors in rest sizes of the skeleton.

usage: edit_check.py EDITED.bvh SOURCE.bvh REQUEST.json
REQUEST.json: {"pieces": [[a, b, o], ...], "up": 1 | 2} source frames a..b kept at output frames
o..o+b-a, the skeleton's up axis (default 1);
optional "joints": [joint indices] (only those joints were kept: their local rotations are
compared); optional "path": {"points": [[a, b], ...], "speed_per_frame": u, "closed": bool,
"up": 1 | 2} (the root's ground positions against the path, no pieces needed).

Kept frames are compared root-relative: every joint and End Site as seen from the root
(R_root^T (P - P_root)), the root's height, and the root's path over the piece seen from its
first frame (a kept piece is realigned to where the generated part leaves the root: the same up
to a turn about up and a ground translation, shared/DIFFUSION.md).
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from trainer.motion.bvh import read_bvh  # noqa: E402
from trainer.motion.fk import end_site_positions, fk  # noqa: E402
from trainer.motion.motion import local_transforms  # noqa: E402


def posed(motion):
    trans, rots = local_transforms(motion)
    pos, glob = fk(motion.skeleton.parents, trans, rots)
    pts = np.concatenate([pos, end_site_positions(motion.skeleton, pos, glob)], axis=1)
    return trans, rots, pts, glob


def main() -> None:
    got, src = read_bvh(sys.argv[1]), read_bvh(sys.argv[2])
    req = json.loads(Path(sys.argv[3]).read_text())
    size = src.skeleton.rest_size()
    gt, gr, gp, gg = posed(got)
    st, sr, sp, sg = posed(src)
    out = {"frames": int(got.num_frames), "rest_size": size, "pieces": []}
    picked = req.get("joints")
    up = int(req.get("up", 1))
    for a, b, o in req.get("pieces", []):
        n = b - a + 1
        g, s = slice(o, o + n), slice(a, a + 1 + b - a)
        if picked is not None:
            # the kept joints' local rotations (and the root's height when the root is kept)
            rot = float(np.abs(gr[g][:, picked] - sr[s][:, picked]).max())
            out["pieces"].append({"a": a, "b": b, "o": o, "max_rotation_diff": rot})
            continue
        rel_g = np.einsum("fba,fpb->fpa", gg[g, 0], gp[g] - gp[g, :1])
        rel_s = np.einsum("fba,fpb->fpa", sg[s, 0], sp[s] - sp[s, :1])
        root_g = np.einsum("ba,fb->fa", gg[o, 0], gp[g, 0] - gp[o, 0])
        root_s = np.einsum("ba,fb->fa", sg[a, 0], sp[s, 0] - sp[a, 0])
        out["pieces"].append({
            "a": a, "b": b, "o": o,
            "max_pose_diff": float(np.abs(rel_g - rel_s).max()) / size,
            "max_root_path_diff": float(np.abs(root_g - root_s).max()) / size,
            "max_height_diff": float(np.abs(gp[g, 0, up] - sp[s, 0, up]).max()) / size,
        })
    if "path" in req:
        p = req["path"]
        pts = np.asarray(p["points"], dtype=np.float64)
        side, fwd = (np.array([1.0, 0, 0]), np.array([0, 0, 1.0])) if up == 1 else (np.array([-1.0, 0, 0]), np.array([0, 1.0, 0]))
        ground = np.stack([gp[:, 0] @ side, gp[:, 0] @ fwd], axis=1)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = p["speed_per_frame"] * np.arange(len(ground))
        s = np.mod(s, cum[-1]) if p["closed"] else np.clip(s, 0, cum[-1])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        want = pts[k] + ((s - cum[k]) / seg[k])[:, None] * (pts[k + 1] - pts[k])
        dist = np.linalg.norm(ground - want, axis=1)
        out["path"] = {"length": float(cum[-1]), "mean_distance": float(dist.mean()), "max_distance": float(dist.max())}
    print(json.dumps(out))


if __name__ == "__main__":
    main()

"""Read a BVH downloaded from the app with the trainer's parser and FK, and compare it with the
training clip and with the joint positions the app drew. Prints one JSON object.

usage: bvh_check.py DOWNLOADED.bvh CLIP.bvh SHOWN.json
SHOWN.json: {"positions": [F * P * 3 floats, joints then End Sites, file units], "points": P}
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from trainer.motion.bvh import read_bvh  # noqa: E402
from trainer.motion.fk import motion_positions  # noqa: E402


def main() -> None:
    got, clip = read_bvh(sys.argv[1]), read_bvh(sys.argv[2])
    shown = json.loads(Path(sys.argv[3]).read_text())
    gs, cs = got.skeleton, clip.skeleton
    pos = motion_positions(got, end_sites=True)  # (F, J + E, 3)
    drawn = np.asarray(shown["positions"], dtype=np.float64).reshape(pos.shape[0], shown["points"], 3)
    # Rotation channels of every joint but the root (root rotation depends on heading and start).
    rot_cols = [k for j, start in enumerate(gs.channel_offsets()) if j > 0
                for k in range(start, start + len(gs.channels[j])) if gs.channels[j][k - start].endswith("rotation")]
    a, b = got.data[:, rot_cols], clip.data[:, rot_cols]
    n = min(len(a), len(b))
    # Smallest max-abs difference (degrees) between the download and any same-length window of the clip.
    wrap = lambda d: (d + 180.0) % 360.0 - 180.0  # noqa: E731
    windows = [np.abs(wrap(a[:n] - b[s:s + n])).max() for s in range(len(b) - n + 1)]
    windows += [np.abs(wrap(a[s:s + n] - b[:n])).max() for s in range(1, len(a) - n + 1)]
    print(json.dumps({
        "same_names": gs.names == cs.names,
        "same_parents": gs.parents.tolist() == cs.parents.tolist(),
        "same_channels": gs.channels == cs.channels,
        "max_offset_diff": float(np.abs(gs.offsets - cs.offsets).max()),
        "same_end_sites": sorted(gs.end_sites) == sorted(cs.end_sites) and all(
            np.allclose(gs.end_sites[k], cs.end_sites[k], atol=1e-6) for k in gs.end_sites),
        "frame_time": got.frame_time, "clip_frame_time": clip.frame_time,
        "frames": got.num_frames, "clip_frames": clip.num_frames,
        "max_fk_diff": float(np.abs(pos - drawn).max()),
        "rest_size": cs.rest_size(),
        "min_window_diff_deg": float(min(windows)),
    }))


if __name__ == "__main__":
    main()

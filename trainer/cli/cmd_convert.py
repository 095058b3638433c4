"""python -m trainer convert IN.bvh OUT.bvh: the BVH -> features -> BVH round trip.

Runs exactly parse -> (resample to --fps) -> make_spec -> encode -> decode -> write (atomic), so
the output shows what the model's feature space keeps of a clip. Prints one line: frames, fps and
the round trip's largest FK error (every joint and End Site, as a fraction of the rest size).
A bad input, or an output that is the input itself (a link or another spelling of it included),
exits with status 1 and one line naming the problem; no output file is written.
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from ..motion.bvh import read_bvh, save_bvh
from ..errors import UserError
from ..motion.features import REPRESENTATION_SIZE, ROOT_ENCODINGS, decode, encode, make_spec
from ..motion.fk import motion_positions
from ..motion.motion import from_local_transforms

UP_AXES = {"y": 1, "z": 2}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="IN.bvh", help="BVH file to read")
    p.add_argument("output", metavar="OUT.bvh", help="BVH file to write (atomically)")
    p.add_argument("--fps", type=float, default=None, help="resample to this frame rate first (default: keep the clip's)")
    p.add_argument("--up", choices=sorted(UP_AXES), default=None, help="up axis (default: detect it from the clip)")
    p.add_argument("--representation", choices=list(REPRESENTATION_SIZE), default="6d",
                   help="joint rotation features (default: 6d)")
    p.add_argument("--root-encoding", choices=list(ROOT_ENCODINGS), default="heading",
                   help="root motion relative to its heading or to world axes (default: heading)")


def run(args: argparse.Namespace) -> int:
    if not os.path.isfile(args.input):
        raise UserError(f"{args.input}: no such file")
    if os.path.isdir(args.output):
        raise UserError(f"{args.output}: is a folder, expected an output file name")
    if os.path.exists(args.output) and os.path.samefile(args.input, args.output):
        raise UserError(f"{args.output}: is the input file; convert writes the round trip to another file "
                        f"and never replaces its input")
    motion = read_bvh(args.input)
    if args.fps is not None:
        from ..motion.resample import resample

        try:
            motion = resample(motion, args.fps)
        except ValueError as e:
            raise UserError(f"--fps: {e}") from None
    up = UP_AXES[args.up] if args.up else None
    spec = make_spec(motion, args.representation, args.root_encoding, up_axis=up)
    x, start = encode(motion, spec)
    trans, rots = decode(x, spec, motion.skeleton, start)
    out = from_local_transforms(motion.skeleton, trans, rots, motion.frame_time)
    err = np.abs(motion_positions(out) - motion_positions(motion)).max() / motion.skeleton.rest_size()
    try:
        save_bvh(out, args.output)
    except OSError as e:
        raise UserError(f"{args.output}: cannot write the file ({e.strerror or e})") from None
    print(f"wrote {args.output}: {out.num_frames} frames at {out.fps:.6g} fps, {spec.num_channels} feature "
          f"channels ({args.representation}, {args.root_encoding}, {'Y' if spec.up_axis == 1 else 'Z'}-up), "
          f"round-trip FK error {err:.2g} of the rest size")
    return 0

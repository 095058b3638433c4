"""Command line: python -m trainer <command> [...]; `python -m trainer <command> --help` for each.

Each command lives in its own module with `add_arguments(parser)` and `run(args) -> int`.
Errors the user can fix (a malformed BVH, a clip too short, a missing file) are printed as one
line and exit with status 1, never with a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one-line help)
COMMANDS = {
    "convert": ("trainer.cmd_convert", "BVH -> features -> BVH round trip, optionally resampled (--fps)"),
    "demo-motion": ("trainer.demo_motion", "write the project's own procedural spider animation"),
    "train": ("trainer.train", "train a denoiser on one BVH clip and export model.onnx + manifest.json"),
    "sample": ("trainer.sample", "generate BVH variations from an exported model with onnxruntime"),
    "calibrate": ("trainer.calibrate", "choose a model folder's output smoothing again (manifest.sampling.smoothing)"),
    "eval": ("trainer.cmd_eval", "sample a model and score the samples against the training clip"),
    "evaluate": ("trainer.evaluate", "train and score the default config, baselines and the ablation on several clips"),
    "bench": ("trainer.bench", "measure training and sampling speed, write docs/benchmarks.md"),
    "vectors": ("trainer.vectors", "write the golden test vectors in shared/vectors/"),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trainer", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    for name, (modname, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name != modname:
                raise
            continue  # command not built yet
        mod.add_arguments(p)
        modules[name] = mod
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if args.command not in modules:
        print(f"error: the {args.command} command is not available in this version", file=sys.stderr)
        return 2
    from .bvh import BVHError
    from .errors import UserError

    try:
        return int(modules[args.command].run(args) or 0)
    except (BVHError, UserError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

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
    "convert": ("trainer.cli.cmd_convert", "BVH -> features -> BVH round trip, optionally resampled (--fps)"),
    "demo-motion": ("trainer.motion.demo_motion", "write the project's own procedural spider animation"),
    "train": ("trainer.cli.cmd_train", "train a denoiser on one BVH clip and export model.onnx + manifest.json"),
    "sample": ("trainer.learn.sample", "generate BVH variations from an exported model with onnxruntime"),
    "calibrate": ("trainer.learn.calibrate", "choose a model folder's output smoothing (per variety), default variety and step count again"),
    "distill": ("trainer.learn.distill_model", "train a few-step student of a model folder's network and adopt it if it keeps the quality"),
    "eval": ("trainer.cli.cmd_eval", "sample a model and score the samples against the training clip"),
    "evaluate": ("trainer.evaluation.evaluate", "train and score the default config, baselines and the ablation on several clips"),
    "steps-eval": ("trainer.evaluation.steps_eval", "quality against network calls, DDIM and DPM-Solver++(2M): docs/steps.md"),
    "bench": ("trainer.evaluation.bench", "measure training and sampling speed, write docs/benchmarks.md"),
    "vectors": ("trainer.contract.vectors", "write the golden test vectors in shared/vectors/"),
}


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends "(default: X)" to an option's help, unless the help already speaks of its default
    or there is none to show (None, or a flag that is off unless given)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (each subparser's `command_module` default names its module)."""
    parser = argparse.ArgumentParser(prog="python -m trainer", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (modname, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_, formatter_class=HelpFormatter)
        importlib.import_module(modname).add_arguments(p)
        p.set_defaults(command_module=modname)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    from ..errors import UserError
    from ..motion.bvh import BVHError

    try:
        return int(importlib.import_module(args.command_module).run(args) or 0)
    except (BVHError, UserError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130

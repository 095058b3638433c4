"""The command line's help: every option of every command described, defaults shown, train's
options in groups, each config flag with the TrainConfig default."""
from __future__ import annotations

import argparse
import dataclasses

from trainer.cli.main import COMMANDS, build_parser
from trainer.learn.config import TrainConfig, shown_default


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def options(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if not isinstance(a, argparse._HelpAction)]


def test_every_option_of_every_command_has_a_description():
    subs = subparsers()
    assert sorted(subs) == sorted(COMMANDS)
    for name, p in subs.items():
        for a in options(p):
            assert a.help and a.help.strip(), f"{name} {a.option_strings or a.dest}: no help"


def test_every_option_with_a_default_shows_it():
    for name, p in subparsers().items():
        fmt = p._get_formatter()
        for a in options(p):
            if a.option_strings and a.help is not argparse.SUPPRESS and not any(
                    a.default is v for v in (None, False, argparse.SUPPRESS)):
                assert "default" in fmt._get_help_string(a), f"{name} {a.option_strings}: default {a.default!r} not shown"


def test_train_help_shows_each_config_default_in_groups():
    text = " ".join(subparsers()["train"].format_help().split())  # unwrapped
    for title in ("input and output:", "features:", "model:", "training:", "run:"):
        assert title in text
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        assert flag in text, flag
        assert f"(default: {shown_default(f)})" in text, f.name
    assert "(default: 6d)" in text and "(default: 10)" in text and "(default: detected from the clip)" in text
    body = text[text.index("options:"):]  # past the usage line
    assert body.index("features:") < body.index("--fps FPS") < body.index("model:") < body.index("--depth DEPTH")


"""scripts/trainer.sh, which `npm run train` and `npm run trainer` call: it prepares .venv
(scripts/ensure-python.sh) and runs `python -m trainer` with the arguments, from any folder."""
from __future__ import annotations

import json
import subprocess

from conftest import REPO

from trainer.cli.main import COMMANDS

SCRIPT = REPO / "scripts" / "trainer.sh"


def test_help_lists_every_command_from_any_folder(tmp_path):
    r = subprocess.run(["bash", str(SCRIPT), "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    for name in COMMANDS:
        assert name in r.stdout
    r = subprocess.run(["bash", str(SCRIPT), "train", "--help"], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0 and "--minutes" in r.stdout, r.stderr


def test_npm_scripts_go_through_it():
    scripts = json.loads((REPO / "package.json").read_text())["scripts"]
    assert scripts["train"] == "bash scripts/trainer.sh train"
    assert scripts["trainer"] == "bash scripts/trainer.sh"

#!/usr/bin/env bash
# npm run train / npm run trainer: the trainer's command line, installing the Python side first.
# ensure-python.sh prints "[setup] installing Python packages ..." when it has work to do (the first
# run takes a few minutes) and is silent otherwise. Paths in the arguments are relative to the
# current folder, as with `.venv/bin/python -m trainer`.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/ensure-python.sh" >&2
export PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}"
exec "$root/.venv/bin/python" -m trainer "$@"

#!/usr/bin/env bash
# Creates .venv and installs requirements.txt into it when missing or when the
# requirements changed since the last install (a stamp file holds their hash).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
want=$(sha1sum requirements.txt | cut -d' ' -f1)
stamp=.venv/.requirements.sha1
if [ -x .venv/bin/python ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
echo "[setup] installing Python packages into .venv (first run takes a few minutes)"
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -r requirements.txt
echo "$want" > "$stamp"

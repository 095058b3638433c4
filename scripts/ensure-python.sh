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
if ! { .venv/bin/python -m pip install --quiet --upgrade pip && .venv/bin/python -m pip install --quiet -r requirements.txt; }; then
  # torch from PyPI brings its CUDA libraries: a fresh install took 8.9 GB of disk at its peak and left 5.8 GB in .venv
  free=$(df -Pk .venv "${TMPDIR:-/tmp}" 2>/dev/null | awk 'NR > 1 && !seen[$6]++ {printf "%s%.1f GB free on %s", (n++ ? ", " : ""), $4 / 1048576, $6}')
  echo "[setup] installing requirements.txt into .venv failed (pip says why above; ${free:-free space unknown}); the packages" \
       "need about 9 GB free while they install, 6 GB of it kept in .venv (torch with its CUDA libraries is most of it). Free some space" \
       "or point TMPDIR at a larger disk, then run the command again." >&2
  exit 1
fi
echo "$want" > "$stamp"

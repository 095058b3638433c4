#!/usr/bin/env bash
# npm test: install what is missing, then run every suite. Exits non-zero when any suite fails;
# the suites after a failing one still run, so one run shows every failure.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-node.sh || exit 1
bash scripts/ensure-python.sh || exit 1
bash scripts/ensure-chromium.sh || exit 1

failed=()
run() {
  local name=$1; shift
  echo
  echo "=== $name: $*"
  if "$@"; then echo "=== $name: ok"; else echo "=== $name: FAILED"; failed+=("$name"); fi
}
run pytest .venv/bin/python -m pytest -q tests/python
run tsc npx tsc --noEmit
run vitest npx vitest run
if [ -d tests/browser ] && ls tests/browser/*.test.mjs >/dev/null 2>&1; then
  run build npx vite build --logLevel warn
  run browser node tests/browser/run.mjs
fi
echo
if [ ${#failed[@]} -gt 0 ]; then
  echo "FAILED suites: ${failed[*]}"
  exit 1
fi
echo "all suites passed"

#!/usr/bin/env bash
# npm start: install what is missing, then serve the web app (dev server, cross-origin isolated).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-node.sh
exec npx vite --host 127.0.0.1 --port "${PORT:-5173}" "$@"

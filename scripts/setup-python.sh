#!/usr/bin/env bash
# Creates (or updates) the project's Python venv at .venv with the pinned
# packages of requirements.txt, all from PyPI. Idempotent: a second run with
# nothing changed takes seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
stamp="$VENV/.requirements.sha"
want=$(cat requirements.txt scaleout/pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  "$VENV/bin/pip" install -q --upgrade pip
  "$VENV/bin/pip" install -q -r requirements.txt
  # ftc_ray (python -m ftc_ray), editable: its code is this checkout's.
  "$VENV/bin/pip" install -q --no-deps -e scaleout
  echo "$want" > "$stamp"
fi

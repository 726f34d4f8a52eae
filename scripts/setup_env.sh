#!/usr/bin/env bash
# Create the project's virtual environment (.venv) from requirements.txt and build the
# workspace with colcon. Idempotent: the venv is rebuilt only when requirements.txt changes.
# Usage: scripts/setup_env.sh            (source-able too: leaves the venv and install active)
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
VENV="$ROOT/.venv"
STAMP="$VENV/.requirements.sha256"
want="$(sha256sum requirements.txt | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  echo "[setup] creating virtual environment in $VENV"
  rm -rf "$VENV"
  "$PYTHON" -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --upgrade pip 2>&1 | { grep -v "^WARNING: Location" || true; }
  "$VENV/bin/python" -m pip install --quiet -r requirements.txt 2>&1 | { grep -v "^WARNING: Location" || true; }
  touch "$VENV/COLCON_IGNORE"
  echo "$want" > "$STAMP"
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"
echo "[setup] colcon build"
mkdir -p log && colcon build --base-paths src tests --event-handlers console_cohesion- summary+ > log/colcon_build.txt 2>&1 \
  || { mkdir -p log; cat log/colcon_build.txt 2>/dev/null; echo "[setup] colcon build FAILED"; exit 1; }
tail -n 3 log/colcon_build.txt
set +u
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"

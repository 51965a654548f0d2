#!/usr/bin/env bash
# Makes (or reuses) the project's Python venv and prints the path of its python.
#
# One venv serves every Python-side check: the real PettingZoo Pistonball and
# SuperSuit (reference frames, traces and episode statistics to compare the
# port against), and maturin + pytest (the cliplab_pistonball package and its
# tests), and tensorboard (reading back the event files every run writes).
# Versions are pinned so reference data is reproducible.
#
#   PY=$(scripts/python-venv.sh)          # default folder: target/py-venv
#   CLIPLAB_VENV=/some/dir scripts/python-venv.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${CLIPLAB_VENV:-$root/target/py-venv}"
stamp="$venv/.cliplab-requirements"
requirements="pettingzoo==1.28.0 pygame-ce==2.5.8 pymunk==7.4.0 gymnasium==1.4.0 numpy supersuit==3.11.0 tinyscaler==1.2.8 maturin==1.16.0 pytest==9.2.0 tensorboard==2.22.0"

if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$requirements" ]; then
  python3 -m venv "$venv" >&2
  # shellcheck disable=SC2086
  "$venv/bin/pip" install --quiet --disable-pip-version-check $requirements >&2
  echo "$requirements" > "$stamp"
fi
echo "$venv/bin/python"

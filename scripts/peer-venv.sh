#!/usr/bin/env bash
# Makes (or reuses) the venv for scripts/peer_learner_bench.py (PyTorch and JAX
# peers of cliplab's fused learner step) and prints the path of its python.
#
# Pinned so peer timings are reproducible. torch is the plain PyPI wheel: only
# PyPI is reachable here, and PyPI's Linux x86_64 torch is the CUDA build
# (torch-2.16.0 wheel 547 MB, plus ~5 GB of nvidia-*/cuda-toolkit/triton wheels;
# the venv is ~6.2 GB). The benchmark runs it on the CPU only. Installing torch
# with --no-deps does not work: `import torch` then fails with
# "libcublasLt.so.*[0-9] not found".
#
#   PY=$(scripts/peer-venv.sh)          # default folder: target/peer-venv
#   PEER_VENV=/some/dir scripts/peer-venv.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${PEER_VENV:-$root/target/peer-venv}"
stamp="$venv/.peer-requirements"
requirements="torch==2.16.0 jax[cpu]==0.10.2 jaxlib==0.10.2 optax==0.2.9 numpy==2.4.6"

if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$requirements" ]; then
  echo "peer-venv: installing into $venv: $requirements" >&2
  python3 -m venv "$venv" >&2
  # shellcheck disable=SC2086
  "$venv/bin/pip" install --quiet --disable-pip-version-check --progress-bar off $requirements >&2
  echo "$requirements" > "$stamp"
  "$venv/bin/python" - >&2 <<'EOF'
import importlib.metadata as m
print("peer-venv: installed " + " ".join(f"{p}=={m.version(p)}" for p in ("torch", "jax", "jaxlib", "optax", "numpy")))
EOF
fi
echo "$venv/bin/python"

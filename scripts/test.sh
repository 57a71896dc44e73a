#!/usr/bin/env bash
# Set up if needed, then run the whole test suite (pytest, launch-free).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$ROOT/.build/numba}"   # compiled kernels (agb_common/jit.py)
export HOME="${HOME:-$ROOT/.build}" ROS_LOG_DIR="${ROS_LOG_DIR:-$ROOT/.build/ros_logs}"
cd "$ROOT"
# `pytest`, not `python -m pytest`: the installed packages are tested, not the checkout
exec "$ROOT/.venv/bin/pytest" "$@"

#!/usr/bin/env bash
# The main job: set up if needed, then run the unbalance run-up over ROS 2
# without control, with the PID (J4's gains), with the LQR (observer + integral) controller
# and with the retuned PID (pid_retuned: NOT the thesis' gains, controller.yaml);
# bags and figures go to out/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$ROOT/.build/numba}"   # compiled kernels (agb_common/jit.py)
export HOME="${HOME:-$ROOT/.build}" ROS_LOG_DIR="${ROS_LOG_DIR:-$ROOT/out/ros_logs}"
cd "$ROOT"
# --jobs auto: the four run-ups one per core at a time, in worker processes forked after one
# warm-up (imports, the plant's model; same bags as one after the other; agb_tools/commands/runup.py)
exec "$ROOT/.venv/bin/agb" runup --modes off,pid,lqr,pid_retuned --jobs auto --out "${AGB_OUT:-out}" "$@"

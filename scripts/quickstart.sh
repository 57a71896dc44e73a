#!/usr/bin/env bash
# The main job: set up if needed, then run the unbalance run-up over ROS 2
# without control, with the PID and with the LQR (observer + integral) controller;
# bags and figures go to out/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
export HOME="${HOME:-$ROOT/.build}" ROS_LOG_DIR="${ROS_LOG_DIR:-$ROOT/out/ros_logs}"
cd "$ROOT"
exec "$ROOT/.venv/bin/agb" runup --modes off,pid,lqr --out "${AGB_OUT:-out}" "$@"

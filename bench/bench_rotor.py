"""Benchmark of the rotor FE model (issue 3): python bench/bench_rotor.py

Pins BLAS/OpenMP threads to 1 before numpy is imported, then reports the median of
repeats of
  * a full-model modal solve at one speed (72 DOF, 144-state first-order form,
    8 modes with shapes; and all 72 modes with the full eig for comparison),
  * a 25-speed Campbell 0-12,000 rpm (8 branches, critical speeds refined by Brent),
  * model assembly (17 elements, vectorised).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

root = Path(__file__).resolve().parents[1]
for pkg in ("agb_plant_sim", "agb_tools"):
    sys.path.insert(0, str(root / pkg))

import numpy as np  # noqa: E402

from agb_plant_sim.rotor import campbell, modal  # noqa: E402
from agb_plant_sim.rotor.rig import build_rig, load_rig_params  # noqa: E402


def median_time(fn, repeats):
    fn()                                   # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts))


def main():
    p = load_rig_params()
    model = build_rig(p)
    W = 8000 * np.pi / 30
    speeds = np.linspace(0, 12000, 25)
    rows = [
        ("assembly (build M, K, G of 17 elements)", lambda: build_rig(p), 50),
        ("modal at 8000 rpm, 8 modes + shapes", lambda: modal(model, W, n_modes=8), 100),
        ("modal at 8000 rpm, all 72 modes (full eig)", lambda: modal(model, W), 50),
        ("Campbell 25 speeds 0-12000 rpm, 8 branches, Brent-refined criticals",
         lambda: campbell(model, speeds, 8), 10),
        ("Campbell 25 speeds, 8 branches, criticals interpolated",
         lambda: campbell(model, speeds, 8, refine=False), 10),
    ]
    import numpy
    import scipy
    print(f"numpy {numpy.__version__}, scipy {scipy.__version__}, threads pinned to 1, "
          f"{os.cpu_count()} CPUs")
    for name, fn, n in rows:
        med, mn = median_time(fn, n)
        print(f"{name:72s} median {med * 1e3:8.2f} ms  (min {mn * 1e3:.2f} ms, n={n})")


if __name__ == "__main__":
    main()

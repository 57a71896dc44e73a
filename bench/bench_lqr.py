"""Benchmark of the LQR design and controller step: python bench/bench_lqr.py

Pins BLAS/OpenMP threads to 1 before numpy is imported, then reports
  * the one-off import of python-control (dominates a cold controller start),
  * the design pieces: rotor model + cached bearing table, 144-state eigen-
    decomposition + reduction + ZOH, dlqr + observer placement (median of
    repeats, the in-process memo bypassed),
  * one ``StateFeedbackController.update`` and one ``PIDController.update``
    (the per-sample cost at 5 kHz), and the part of it spent in the input
    guard (``StateGuard._bad`` + ``_finite``: the range and finiteness checks),
    measured in the same run.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

root = Path(__file__).resolve().parents[1]
for pkg in ("agb_plant_sim", "agb_controller", "agb_tools"):
    sys.path.insert(0, str(root / pkg))

import numpy as np  # noqa: E402


def median_time(fn, repeats):
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main():
    t0 = time.perf_counter()
    import control  # noqa: F401
    t_import = time.perf_counter() - t0
    from agb_common.params import load
    from agb_controller import design_model as dmod
    from agb_controller.lqr import StateFeedbackController, design_lqr

    plant = load("plant")

    def ctx():
        dmod._CONTEXTS.clear()
        dmod._context(plant)

    t_ctx = median_time(ctx, 5)
    t_red = median_time(lambda: dmod.design_model(plant_params=plant), 5)
    dm = dmod.design_model(plant_params=plant)
    t_lqr = median_time(lambda: design_lqr(dm, observer_speed=0.3), 5)
    c = StateFeedbackController(design_lqr(dm, observer_speed=0.3))
    rng = np.random.default_rng(0)
    es = rng.normal(0, 1e-6, (5000, 2))

    def steps():
        for e in es:
            c.update(e)

    t_step = median_time(steps, 3) / len(es)
    from agb_controller.pid import build_controller
    pid = build_controller("pid")

    def pid_steps():
        for e in es:
            pid.update(e)

    t_pid = median_time(pid_steps, 3) / len(es)
    u = np.zeros(2)

    def guard():
        for e in es:
            c._bad(e)
            c._finite(u)

    t_guard = median_time(guard, 3) / len(es)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from benchlib import Report
    rep = Report("lqr")
    rep.add("import control (once per process)", t_import, n=1)
    rep.add("rotor model + table (bearing table from the disk cache)", t_ctx, n=5)
    rep.add("eig + reduction + ZOH", t_red, n=5)
    rep.add("dlqr + observer placing", t_lqr, n=5)
    rep.add("controller update, per sample (median of 3 x 5000)", t_step, n=3, floor=2e-4,
            floor_label="the 200 us sample budget")
    rep.add("PID update, per sample (median of 3 x 5000)", t_pid, n=3, floor=2e-4,
            floor_label="the 200 us sample budget")
    rep.add("input guard (range + finiteness checks), per sample", t_guard, n=3, floor=t_step,
            floor_label="the LQR update of this run")
    rep.emit()


if __name__ == "__main__":
    main()

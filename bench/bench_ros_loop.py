"""Cost of one simulated sample of the lock-stepped loop over ROS 2.

Runs the same short PID run-up (plant, controller, run-up profile, recorder
nodes in one process) with the events executor and the single-threaded
executor, and the bare plant core without ROS, and prints microseconds per
step and the ratios. Threads pinned to 1.
"""
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"
os.environ.setdefault("HOME", "/tmp")

import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402


def core_step_us(model, n=10000):
    from agb_plant_sim.params import load
    from agb_plant_sim.plant import PlantSimulation
    sim = PlantSimulation(load("plant", [f"model={model}"]))
    sim.set_speed(700.0)
    u = np.zeros(2)
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step(u)
    return (time.perf_counter() - t0) / n * 1e6


def loop_step_us(executor, model="fe_linear"):
    from agb_tools.runup import RunupConfig, run_runup
    os.environ["AGB_EXECUTOR"] = executor
    with tempfile.TemporaryDirectory() as d:
        r = run_runup(RunupConfig(mode="pid", start_rpm=1000, end_rpm=3000, rate_rpm_s=4000,
                                  dwell=0.02, hold=0.02, bag=Path(d) / "b", namespace=f"/bench_{executor}",
                                  plant_overrides=[f"model={model}"]))
    return r.wall_time / r.steps * 1e6, r.steps


if __name__ == "__main__":
    core2 = min(core_step_us("equivalent_2dof") for _ in range(3))
    core = min(core_step_us("fe_linear") for _ in range(3))
    ev, n = min(loop_step_us("events") for _ in range(3))
    ev2, _ = min(loop_step_us("events", "equivalent_2dof") for _ in range(3))
    st, _ = min(loop_step_us("single") for _ in range(2))
    print(f"plant core step, fe_linear (144 states + valves): {core:8.1f} us/step")
    print(f"plant core step, equivalent_2dof:                 {core2:8.1f} us/step  ({core / core2:.0f}x cheaper)")
    print(f"ROS loop fe_linear, EventsExecutor ({n} steps):  {ev:8.1f} us/step  ({1e6 / ev:6.0f} steps/s, "
          f"{ev / 200:.2f}x real time at Ts = 0.2 ms)")
    print(f"ROS loop equivalent_2dof, EventsExecutor:         {ev2:8.1f} us/step")
    print(f"ROS loop fe_linear, SingleThreadedExecutor:       {st:8.1f} us/step  ({st / ev:.1f}x the events executor)")
    print(f"share of the step spent in the plant (events):    {core / ev * 100:8.0f} %")

"""Compute cores of one 5 kHz loop step (issue 10): plant step + valves + controller update.

    python bench/bench_core_step.py          (or: agb bench core_step [--json])

Threads pinned to 1. BEFORE is each core as it was before issue 10's core work (commit
``BASE``, read from the git history: fe_plant.py, piezo_valve.py, pid.py, lqr.py), AFTER the
installed cores, measured in the same run on the same inputs (a speed ramp through the
grid, so every step blends two grid models; valve commands and errors as in a run-up).
Per step of the lock-stepped loop the cores do: the plant step with its outputs read
(``step``, ``disc``, ``journal``: what ``PlantSimulation.step_effective`` calls), the
valves' step (valve node) and one controller update. Each is reported with the 200 us
sample budget as floor and BEFORE/AFTER as a ratio (the ratio, not the absolute time, is
what carries over on this shared 2-core machine; the load average is printed). Times are
the thread's CPU time, best of interleaved chunks. AFTER is given on the numpy path and,
when numba is installed, on the compiled kernels, with numba's per-process cost (import +
first kernel, cold and warm cache) that a run pays once.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from benchlib import Report  # noqa: E402

BASE = "b730416"          # main before issue 10's compute-core work: the BEFORE of every figure
BUDGET = 2e-4             # s: one sample at 5 kHz
N = 2000                  # steps of input (a ramp through the speed grid)
CHUNK = 100               # steps per timed chunk
REPEATS = 200             # chunks per variant


def load_base(path: str, name: str, swap: dict | None = None) -> types.ModuleType:
    """Module ``path`` of commit BASE from the git history (``swap``: sys.modules entries
    replaced while it is executed, so it imports its own era's siblings)."""
    root = Path(__file__).resolve().parents[1]
    try:
        src = subprocess.run(["git", "-C", str(root), "show", f"{BASE}:{path}"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(f"bench_core_step: needs the git history with commit {BASE} for the "
                         f"BEFORE figures ({exc})") from None
    mod = types.ModuleType(name)
    sys.modules[name] = mod                      # dataclasses look their module up
    saved = {k: sys.modules.get(k) for k in (swap or {})}
    sys.modules.update(swap or {})
    try:
        exec(compile(src, name, "exec"), mod.__dict__)
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    return mod


def interleaved(fns: dict) -> dict:
    """(best, median) CPU seconds per step of each ``fn(k)``, timed in chunks of CHUNK
    steps taken in turn (so a change of the machine's load hits every variant alike)."""
    times: dict = {name: [] for name in fns}
    for fn in fns.values():
        for k in range(CHUNK):                       # warm-up
            fn(k)
    for r in range(REPEATS):
        k0 = (r * CHUNK) % N
        for name, fn in fns.items():
            t0 = time.thread_time()
            for k in range(k0, k0 + CHUNK):
                fn(k)
            times[name].append((time.thread_time() - t0) / CHUNK)
    return {name: (float(np.min(t)), float(np.median(t))) for name, t in times.items()}


NUMBA_PROBE = r"""
import time
t0 = time.perf_counter()
import numpy as np, scipy.linalg
t1 = time.perf_counter()
from agb_common import jit
from agb_plant_sim.scheduled_step import ScheduledStep
ScheduledStep(np.zeros((2, 6, 10)), np.zeros((2, 2, 4)), 5.0, compiled=True)
print(time.perf_counter() - t1)
"""


LQR_PROBE = r"""
import sys, time
t0 = time.perf_counter()
from agb_controller.pid import build_controller
build_controller("lqr")
print(time.perf_counter() - t0, "control" in sys.modules)
"""


def lqr_start_cost() -> dict:
    """A fresh process's LQR controller build (imports, design model, gains) with the gains'
    disk cache empty (dlqr + place_poles, importing python-control and scipy.signal) and warm;
    the bearing tables come from the usual cache in both."""
    import shutil
    import tempfile

    from agb_plant_sim.bearing.table import cache_dir
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for f in cache_dir().glob("bearing_table_*"):
            shutil.copy(f, d)
        env = dict(os.environ, AGB_CACHE_DIR=d)
        for label in ("solved (cache empty)", "from the cache"):
            r = subprocess.run([sys.executable, "-c", LQR_PROBE], env=env, capture_output=True, text=True)
            sec, imported = r.stdout.split()[-2:] if r.returncode == 0 else ("nan", "?")
            out[label] = (float(sec), imported == "True")
    return out


def numba_fixed_cost() -> dict:
    """Per-process cost of the compiled path (import numba + the first kernel, numpy and
    scipy already imported as in every node), with an empty cache (cold) and again (warm)."""
    import tempfile
    out = {}
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold", "warm", "warm again"):
            r = subprocess.run([sys.executable, "-c", NUMBA_PROBE], env=env, capture_output=True, text=True)
            out[label] = float(r.stdout.split()[-1]) if r.returncode == 0 else math.nan
    return out


def main() -> None:
    from agb_common import jit
    from agb_common.params import load
    from agb_plant_sim.piezo_valve import build_valves
    from agb_plant_sim.plant import valve_params
    from agb_plant_sim.scheduled_step import ScheduledStep

    rep = Report("core_step")
    have_numba = jit.available() and jit.enabled()
    p = load("plant")
    dt = p.float("step.dt")
    # inputs: a ramp 1,000 -> 11,000 rpm over N steps (every step between grid points),
    # valve commands and controller errors of run-up size
    rng = np.random.default_rng(0)
    omega = (np.linspace(1000.0, 11000.0, N) * math.pi / 30).tolist()
    ux = rng.normal(0.0, 0.5, (N, 2)).tolist()
    f_disc = rng.normal(0.0, 0.5, (N, 2))

    # -- plant -------------------------------------------------------------------
    old_fe = load_base("agb_plant_sim/agb_plant_sim/fe_plant.py", "fe_plant_base")
    from agb_plant_sim import fe_plant as new_fe
    t0 = time.perf_counter()
    plants = {"before": old_fe.FELinearPlant(p, dt)}
    t_setup_before = time.perf_counter() - t0
    new_fe._RIGS.clear()
    new_fe._OPERATORS.clear()
    t0 = time.perf_counter()
    plants["numpy"] = new_fe.FELinearPlant(p, dt)
    t_setup_after = time.perf_counter() - t0
    t0 = time.perf_counter()
    plants["numba"] = new_fe.FELinearPlant(p, dt)
    t_setup_again = time.perf_counter() - t0
    pl = plants["numpy"]
    pl.core = ScheduledStep(pl.core.S, pl.B_inj, pl.bias, compiled=False)
    if not have_numba:
        del plants["numba"]
    valves = build_valves(valve_params(p))
    u_eff = np.array([valves.step(a, b).u_eff for a, b in ux])

    def plant_fn(pl):
        def fn(k):
            pl.step(u_eff[k], f_disc[k], omega[k])
            pl.disc()
            pl.journal()
        return fn

    t_plant = interleaved({k: plant_fn(v) for k, v in plants.items()})
    labels = {"before": "BEFORE", "numpy": "AFTER, numpy (one preallocated product)",
              "numba": "AFTER, numba kernel"}
    for k, (best, med) in t_plant.items():
        kw = dict(floor=BUDGET, floor_label="the 200 us sample budget") if k == "before" else \
            dict(floor=t_plant["before"][0], floor_label="BEFORE of this run", ratio_label="x faster than BEFORE")
        rep.add(f"plant step + disc + journal, {labels[k]}", best, median=med, n=REPEATS, **kw)
    rep.add("plant set-up, BEFORE (bearing table from the disk cache)", t_setup_before, n=1)
    rep.add("plant set-up, AFTER, first in the process", t_setup_after, n=1)
    rep.add("plant set-up, AFTER, again (next run-up: memoised)", t_setup_again, n=1,
            floor=t_setup_before, floor_label="BEFORE of this run", ratio_label="x faster than BEFORE")
    for label, (sec, imported) in lqr_start_cost().items():
        rep.add(f"LQR controller build in a fresh process, gains {label}"
                f"{'' if imported else ' (python-control not imported)'}", sec, n=1)
    if have_numba:
        cost = numba_fixed_cost()
        for label, sec in cost.items():
            rep.add(f"numba per process: import + first kernel, {label} cache", sec, n=1)

    # -- valves ------------------------------------------------------------------
    old_pv = load_base("agb_plant_sim/agb_plant_sim/piezo_valve.py", "piezo_valve_base")
    from agb_plant_sim import piezo_valve as new_pv
    vp = valve_params(p)
    vb = {"before": old_pv.build_valves(vp),
          "numpy": new_pv.FourValves(new_pv.ValveParams.from_params(vp), compiled=False)}
    if have_numba:
        vb["numba"] = new_pv.FourValves(new_pv.ValveParams.from_params(vp), compiled=True)

    def valve_fn(v):
        def fn(k):
            v.step(ux[k][0], ux[k][1])
        return fn

    t_valve = interleaved({k: valve_fn(v) for k, v in vb.items()})
    vlabels = {"before": "BEFORE", "numpy": "AFTER, numpy (unchanged)", "numba": "AFTER, numba kernel"}
    for k, (best, med) in t_valve.items():
        kw = dict(floor=BUDGET, floor_label="the 200 us sample budget") if k == "before" else \
            dict(floor=t_valve["before"][0], floor_label="BEFORE of this run", ratio_label="x faster than BEFORE")
        rep.add(f"valves step (4 stacks, local PD, hysteresis), {vlabels[k]}", best, median=med, n=REPEATS, **kw)

    # -- controllers ---------------------------------------------------------------
    old_pid = load_base("agb_controller/agb_controller/pid.py", "pid_base")
    old_lqr = load_base("agb_controller/agb_controller/lqr.py", "lqr_base", swap={"agb_controller.pid": old_pid})
    from agb_controller.pid import build_controller
    es = (np.random.default_rng(1).normal(0.0, 2e-6, (N, 2)))
    el = es.tolist()
    new_lqr = build_controller("lqr")
    cp = load("controller")
    ctrl = {"pid before": old_pid.build_controller("pid"), "pid after": build_controller("pid"),
            "lqr before": old_lqr.StateFeedbackController(new_lqr.d, cp.floats("reference", 2), cp.float("sample_time"),
                                                          cp.float("output_limit"),
                                                          measurement_range=cp.float("measurement_range")),
            "lqr after": new_lqr}
    fns = {"pid before": lambda k: ctrl["pid before"].update(es[k]),
           "pid after, update(array)": lambda k: ctrl["pid after"].update(es[k]),
           "pid after, update2(floats)": lambda k: ctrl["pid after"].update2(*el[k]),
           "lqr before": lambda k: ctrl["lqr before"].update(es[k]),
           "lqr after, update2(floats)": lambda k: ctrl["lqr after"].update2(*el[k])}
    t_ctrl = interleaved(fns)
    for k, (best, med) in t_ctrl.items():
        base = k.split(",")[0].replace(" after", " before")
        kw = dict(floor=BUDGET, floor_label="the 200 us sample budget") if k == base else \
            dict(floor=t_ctrl[base][0], floor_label="BEFORE of this run", ratio_label="x faster than BEFORE")
        rep.add(f"controller {k}", best, median=med, n=REPEATS, **kw)

    # -- one step of the cores, cumulative as the issue lists the options -------------------
    b = t_plant["before"][0] + t_valve["before"][0] + t_ctrl["pid before"][0]
    rows = [("BEFORE (plant + valves + PID update)", b),
            ("+ plant as one preallocated product (numpy)",
             t_plant["numpy"][0] + t_valve["before"][0] + t_ctrl["pid before"][0])]
    if have_numba:
        rows.append(("+ plant kernel compiled (numba)", t_plant["numba"][0] + t_valve["before"][0] + t_ctrl["pid before"][0]))
        rows.append(("+ controller on floats (update2)", t_plant["numba"][0] + t_valve["before"][0]
                     + t_ctrl["pid after, update2(floats)"][0]))
        rows.append(("+ valves compiled (numba): AFTER", t_plant["numba"][0] + t_valve["numba"][0]
                     + t_ctrl["pid after, update2(floats)"][0]))
    else:
        rows.append(("+ controller on floats (update2): AFTER without numba", t_plant["numpy"][0] + t_valve["numpy"][0]
                     + t_ctrl["pid after, update2(floats)"][0]))
    for label, sec in rows:
        kw = dict(floor=BUDGET, floor_label="the 200 us sample budget")
        if sec is not b:
            kw = dict(floor=b, floor_label="BEFORE of this run", ratio_label="x faster than BEFORE")
        rep.add(f"cores of one step: {label}", sec, **kw)
    rep.note("cumulative: " + "; ".join(f"{lab} {sec * 1e6:.1f} us" for lab, sec in rows)
             + f"; the 200 us budget -> {rows[-1][1] / BUDGET * 100:.0f} % of it")
    rep.note(f"CPU time of this thread (time.thread_time), best of {REPEATS} interleaved chunks of {CHUNK} steps; "
             f"load average at start {rep.load_start[0]:.2f}, now {os.getloadavg()[0]:.2f} (2 cores)")
    rep.emit()


if __name__ == "__main__":
    main()

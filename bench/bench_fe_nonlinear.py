"""Cost per sample and real-time factor of the nonlinear plant (fe_nonlinear), production and coarse film grid.

    python bench/bench_fe_nonlinear.py        (or: agb bench fe_nonlinear)

Measured in the same run (threads pinned to 1), per simulated sample Ts = 0.2 ms:
  * the plant core (``PlantSimulation.step``, valves in process, unbalance of plant.yaml) of
    fe_nonlinear on the production grid (bearing.yaml, 96 x 24) and on the coarse grid
    (plant.yaml fe_nonlinear.coarse_grid, 48 x 12), at 3,000 rpm and at 7,500 rpm (between the
    first critical speeds), against the 200 us sample budget (real-time factor = Ts / step) and
    against fe_linear's core step (floor: the same rig linearised);
  * a sample in contact (self-acting film, journal resting on the sleeve: 64 rotor sub-samples
    and the staggered film), coarse grid;
  * the coarse grid's error against the production grid (same run): static equilibrium at
    0 / 6,000 / 12,000 rpm, synchronous K and D there, and the unbalance response at 7,500 rpm.
Wall times are best of repeats; CPU time (time.process_time) is printed too.
"""
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"
os.environ.setdefault("HOME", "/tmp")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from benchlib import Report  # noqa: E402

TS = 2e-4


def core_step(overrides, rpm, n, repeats=3):
    """(best wall, best CPU) seconds per PlantSimulation.step at ``rpm`` after a warm-up."""
    from agb_common.params import load
    from agb_plant_sim.plant import PlantSimulation
    sim = PlantSimulation(load("plant", overrides))
    om = rpm * math.pi / 30
    reset = getattr(sim.plant, "reset", None)
    if reset is not None:
        reset(om)
    sim.omega = sim.omega_target = om
    u = np.zeros(2)
    for _ in range(100):
        sim.step(u)
    best = (math.inf, math.inf)
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            sim.step(u)
        best = min(best, ((time.perf_counter() - t0) / n, (time.process_time() - c0) / n))
    stats = getattr(sim.plant, "statistics", dict)()
    return best, stats


def coarse_grid_error(rep):
    """Equilibrium, K, D: coarse vs production grid (4 bar, 5 V, the weight share)."""
    from agb_common.params import load
    from agb_plant_sim.bearing import GasBearing
    from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load
    W = gas_bearing_static_load(build_rig(load("rotor")))
    c = load("plant").section("fe_nonlinear.coarse_grid")
    prod = GasBearing(overrides=["injection.supply_pressure=4e5"])
    coarse = GasBearing(overrides=["injection.supply_pressure=4e5", f"grid.n_theta={c.int('n_theta')}",
                                   f"grid.n_z={c.int('n_z')}"])
    worst = dict(e=0.0, K=0.0, D=0.0)
    for rpm in (0.0, 6000.0, 12000.0):
        om = rpm * math.pi / 30
        out = []
        for gb in (prod, coarse):
            q = gb.equilibrium(W, 0.0, om)
            k = gb.coefficients(q.eX, q.eY, om, static=q.static)
            out.append((np.array([q.eX, q.eY]), k.K, k.D))
        (ep, Kp, Dp), (ec, Kc, Dc) = out
        de = float(np.hypot(*(ec - ep)))
        dK = float(np.abs(Kc - Kp).max() / np.abs(Kp).max())
        dD = float(np.abs(Dc - Dp).max() / np.abs(Dp).max())
        worst = dict(e=max(worst["e"], de), K=max(worst["K"], dK), D=max(worst["D"], dD))
        rep.note(f"  coarse vs production grid at {rpm:6.0f} rpm: equilibrium {de * 1e9:6.1f} nm "
                 f"(|e| {np.hypot(*ep) * 1e6:.2f} um), K {dK * 100:.2f} %, D {dD * 100:.2f} % (of the largest term)")
    return worst


def unbalance_error(rep, rpm=7500.0, n=1500):
    """Disc 1X amplitude at ``rpm`` (plant.yaml's unbalance), coarse vs production grid."""
    from agb_common.params import load
    from agb_plant_sim.plant import PlantSimulation
    amps = []
    for grid in ("production", "coarse"):
        sim = PlantSimulation(load("plant", ["model=fe_nonlinear", f"fe_nonlinear.film_grid={grid}",
                                             "fe_nonlinear.valves=false"]))
        om = rpm * math.pi / 30
        sim.plant.reset(om)
        sim.omega = sim.omega_target = om
        y = np.array([[sim.step(np.zeros(2))[c] for c in ("x", "y")] for _ in range(n)])[n // 2:]
        amps.append(0.5 * (y.max(0) - y.min(0)))
    d = float(np.abs(amps[1] - amps[0]).max() / np.abs(amps[0]).max())
    rep.note(f"  unbalance response at {rpm:.0f} rpm (disc, peak-to-peak / 2): production "
             f"{amps[0][0] * 1e6:.3f}/{amps[0][1] * 1e6:.3f} um, coarse {amps[1][0] * 1e6:.3f}/"
             f"{amps[1][1] * 1e6:.3f} um (X/Y): {d * 100:.2f} %")
    return d


def main():
    rep = Report("fe_nonlinear")
    print(f"load average {os.getloadavg()[0]:.2f}")
    (lin, lin_cpu), _ = core_step(["model=fe_linear"], 3000.0, 3000)
    rep.add("plant core step, fe_linear (floor of the rows below)", lin, n=3, floor=TS,
            floor_label="the 200 us sample budget", cpu_s=lin_cpu)
    for grid in ("production", "coarse"):
        for rpm in (3000.0, 7500.0):
            (t, cpu), st = core_step(["model=fe_nonlinear", f"fe_nonlinear.film_grid={grid}"], rpm, 300)
            rep.add(f"plant core step, fe_nonlinear, {grid} grid, {rpm:.0f} rpm", t, n=3, floor=lin,
                    floor_label="fe_linear core step", cpu_s=cpu, real_time=TS / t,
                    newton_per_step=st.get("newton_iterations", 0) / max(st.get("steps", 1), 1),
                    factorisations_per_step=st.get("factorisations", 0) / max(st.get("steps", 1), 1))
            rep.note(f"  real-time factor {TS / t:.3f} ({t / TS:.1f}x slower than the rig); CPU {cpu * 1e3:.2f} ms; "
                     f"{st.get('newton_iterations', 0) / max(st.get('steps', 1), 1):.2f} Newton iterations and "
                     f"{st.get('factorisations', 0) / max(st.get('steps', 1), 1):.3f} factorisations per step")
    (t, cpu), st = core_step(["model=fe_nonlinear", "fe_nonlinear.film_grid=coarse",
                              "fe_nonlinear.bearing_overrides=['injection.enabled=false']"], 0.0, 100)
    rep.add("plant core step in contact (on the sleeve), coarse grid", t, n=3, floor=lin,
            floor_label="fe_linear core step", cpu_s=cpu, real_time=TS / t,
            contact_share=st.get("contact_steps", 0) / max(st.get("steps", 1), 1))
    rep.note(f"  real-time factor {TS / t:.3f}; {st.get('contact_steps', 0)} of {st.get('steps', 0)} steps in contact")
    w = coarse_grid_error(rep)
    d = unbalance_error(rep)
    rep.add("coarse-grid error: equilibrium [m], K, D [-], unbalance response [-]", 0.0, n=1,
            equilibrium_m=w["e"], K_rel=w["K"], D_rel=w["D"], unbalance_rel=d)
    rep.note(f"load average at the end {os.getloadavg()[0]:.2f}")
    rep.emit()


if __name__ == "__main__":
    main()

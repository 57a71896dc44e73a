"""Benchmark of the gas bearing model (not a test).

    OMP_NUM_THREADS=1 python bench/bench_bearing.py [--grid-study]

Times, on the production grid of bearing.yaml, one static MRE solve (cold and
warm-started), K, D and B* at that point (each against one LU factorisation of its
Jacobian, measured in the same run), the equilibrium under the weight share, a
25-speed coefficient table (no cache), and at a large bearing number (Lambda = 1000)
a 192 x 48 solve against the same solve at the rig's top speed, and the
factorisation with the previous ordering (MMD_AT_PLUS_A) against COLAMD. ``--grid-study`` adds a
grid-convergence table of force, flow, K and B* at 10 krpm.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "agb_plant_sim"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402
from benchlib import Report, best_of  # noqa: E402

from agb_common.params import load  # noqa: E402
from agb_plant_sim.bearing import GasBearing, rpm_to_rad  # noqa: E402
from agb_plant_sim.bearing.table import coefficient_table  # noqa: E402


def best(fn, n=7):
    tb, tm, out = best_of(fn, n, warmup=False)
    return tb * 1e3, tm * 1e3, out


def lu_time(gb, n=15):
    """Best time of one SuperLU factorisation of the converged Jacobian (the unit of
    work of a Newton step, the floor of the solves)."""
    J = gb._last.jac
    tb, _, _ = best_of(lambda: spla.splu(J, permc_spec=gb.solver.permc), n)
    return tb


def main():
    rep = Report("bearing")
    p = load("bearing")
    gb = GasBearing(p)
    om = rpm_to_rad(8000)
    e = (3e-6, 0.5e-6)
    print(f"grid {gb.grid.nt} x {gb.grid.nz} ({'half' if gb.grid.half else 'full'} length), "
          f"{gb.grid.n} unknowns, {len(gb.orifices)} injectors, Cd model {gb.cd_model.kind}, "
          f"ordering {gb.solver.permc}; load average {os.getloadavg()[0]:.2f}")
    tb, tm, s = best(lambda: gb.static(*e, om, warm=False))
    t_lu = lu_time(gb)
    rep.add(f"static solve (cold start, {s.iterations} Newton its)", tb / 1e3, median=tm / 1e3, n=7,
            floor=t_lu, floor_label="one LU of its Jacobian")
    gb.static(*e, om)
    tb, tm, s = best(lambda: gb.static(e[0] + 1e-8, e[1], om))
    rep.add(f"static solve (warm start, {s.iterations} Newton its)", tb / 1e3, median=tm / 1e3, n=7,
            floor=t_lu, floor_label="one LU of its Jacobian")
    tb, tm, c = best(lambda: gb.coefficients(*e, om, static=s))
    rep.add("K, D, B* given the static", tb / 1e3, median=tm / 1e3, n=7,
            floor=t_lu, floor_label="one LU of its Jacobian")
    tb, tm, c = best(lambda: gb.coefficients(*e, om))
    rep.add("static + K, D, B* (one point)", tb / 1e3, median=tm / 1e3, n=7)
    tb, tm, q = best(lambda: gb.equilibrium(25.0, 0.0, om), n=3)
    rep.add(f"equilibrium from the centre ({q.iterations} its)", tb / 1e3, median=tm / 1e3, n=3)
    t = time.perf_counter()
    tab = coefficient_table(p, use_cache=False, progress=False)
    dt = time.perf_counter() - t
    n = len(tab.speeds_rpm)
    rep.add(f"{n}-speed table (equilibrium + K, D, B* each), {dt / n * 1e3:.1f} ms per speed", dt, n=1)
    # large bearing numbers: Lambda = 1000 (a verification regime; the rig runs at
    # Lambda <= 0.43) on the 192 x 48 grid of the grid study, against the same solve at
    # the rig's top speed on that grid: the ordering must not make it blow up
    g2 = GasBearing(p.with_overrides({"grid.n_theta": 192, "grid.n_z": 48}))
    lam_rig = gb.bearing_number(rpm_to_rad(12000))
    t_rig = best(lambda: g2.coefficients(*e, lam_rig / g2.bearing_number(1.0)), n=3)
    t_hi = best(lambda: g2.coefficients(*e, 1000.0 / g2.bearing_number(1.0)), n=3)
    rep.add("192x48, Lambda = 1000: static + K, D, B* (COLAMD)" if g2.solver.permc == "COLAMD"
            else f"192x48, Lambda = 1000: static + K, D, B* ({g2.solver.permc})",
            t_hi[0] / 1e3, median=t_hi[1] / 1e3, n=3, floor=t_rig[0] / 1e3,
            floor_label=f"same at the rig's top Lambda = {lam_rig:.2f}")
    # the ordering used before issue 10 (minimum degree on A^T + A), on the production
    # grid (on 192 x 48 one such solve took 387 s): factorisation of the same Jacobian
    g3 = GasBearing(p)
    g3.static(*e, 1000.0 / g3.bearing_number(1.0), warm=False)
    J = g3._last.jac
    t_old = best_of(lambda: spla.splu(J, permc_spec="MMD_AT_PLUS_A"), 3)
    t_new = best_of(lambda: spla.splu(J, permc_spec=g3.solver.permc), 15)
    f_old = t_old[2].L.nnz + t_old[2].U.nnz
    f_new = t_new[2].L.nnz + t_new[2].U.nnz
    rep.add(f"96x24, Lambda = 1000: one LU, MMD_AT_PLUS_A (fill {f_old})", t_old[0], median=t_old[1], n=3,
            floor=t_new[0], floor_label=f"{g3.solver.permc} (fill {f_new})")
    rep.emit()
    if "--grid-study" in sys.argv:
        print("\ngrid study at e = (8, -3) um, 10 krpm (relative to the finest grid)")
        rows = []
        for nt, nz in ((32, 8), (48, 12), (64, 16), (96, 24), (144, 36), (192, 48), (288, 72)):
            g = GasBearing(p.with_overrides({"grid.n_theta": nt, "grid.n_z": nz}))
            t = time.perf_counter()
            c = g.coefficients(8e-6, -3e-6, rpm_to_rad(10000))
            dt = time.perf_counter() - t
            rows.append((nt, nz, dt, np.array([c.static.force[0], c.static.force[1], c.static.injected_total,
                                               c.K[0, 0], c.K[0, 1], c.D[0, 0], c.B[0, 0]])))
        ref = rows[-1][3]
        print("  grid      ms     FX      FY     flow    Kxx     Kxy     Dxx     Bxx   (rel. error;"
              " FY, Kxy relative to |F|, Kxx)")
        norm = np.abs(ref).copy()
        norm[1] = np.hypot(ref[0], ref[1])
        norm[4] = abs(ref[3])
        for nt, nz, dt, v in rows:
            err = np.abs(v - ref) / norm
            print(f"{nt:4d}x{nz:<3d} {dt * 1e3:7.1f} " + " ".join(f"{x:7.1e}" for x in err))


if __name__ == "__main__":
    main()

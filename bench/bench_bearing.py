"""Benchmark of the gas bearing model (not a test).

    OMP_NUM_THREADS=1 python bench/bench_bearing.py [--grid-study]

Times, on the production grid of bearing.yaml, one static MRE solve (cold and
warm-started), K, D and B* at that point, the equilibrium under the weight
share, and a 25-speed coefficient table (no cache). ``--grid-study`` adds a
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

import numpy as np  # noqa: E402

from agb_plant_sim.bearing import GasBearing, rpm_to_rad  # noqa: E402
from agb_plant_sim.bearing.table import coefficient_table  # noqa: E402
from agb_plant_sim.params import load  # noqa: E402


def best(fn, n=7):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts) * 1e3, float(np.median(ts)) * 1e3, out


def main():
    p = load("bearing")
    gb = GasBearing(p)
    om = rpm_to_rad(8000)
    e = (3e-6, 0.5e-6)
    print(f"grid {gb.grid.nt} x {gb.grid.nz} ({'half' if gb.grid.half else 'full'} length), "
          f"{gb.grid.n} unknowns, {len(gb.orifices)} injectors, Cd model {gb.cd_model.kind}")
    tb, tm, s = best(lambda: gb.static(*e, om, warm=False))
    print(f"static solve (cold start)      best {tb:7.2f} ms  median {tm:7.2f} ms  ({s.iterations} Newton its)")
    gb.static(*e, om)
    tb, tm, s = best(lambda: gb.static(e[0] + 1e-8, e[1], om))
    print(f"static solve (warm start)      best {tb:7.2f} ms  median {tm:7.2f} ms  ({s.iterations} Newton its)")
    tb, tm, c = best(lambda: gb.coefficients(*e, om, static=s))
    print(f"K, D, B* given the static      best {tb:7.2f} ms  median {tm:7.2f} ms")
    tb, tm, c = best(lambda: gb.coefficients(*e, om))
    print(f"static + K, D, B* (one point)  best {tb:7.2f} ms  median {tm:7.2f} ms")
    tb, tm, q = best(lambda: gb.equilibrium(25.0, 0.0, om), n=3)
    print(f"equilibrium (from centre)      best {tb:7.2f} ms  median {tm:7.2f} ms  ({q.iterations} its)")
    t = time.perf_counter()
    tab = coefficient_table(p, use_cache=False, progress=False)
    dt = time.perf_counter() - t
    n = len(tab.speeds_rpm)
    print(f"{n}-speed table (equilibrium + K, D, B* each): {dt * 1e3:7.1f} ms  = {dt / n * 1e3:.1f} ms per speed")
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

"""Column ordering of the SuperLU factorisation in the MRE Newton solver (issue 10).

    OMP_NUM_THREADS=1 python bench/bearing_ordering.py [--timeout S] [--grids 96x24,192x48]
                                                      [--lambdas 0.1,1,10,100,1000]

For each grid, bearing number Lambda = 6 mu Omega R^2 / (pa h0^2) and SuperLU
``permc_spec`` (NATURAL, MMD_ATA, MMD_AT_PLUS_A, COLAMD) one cold static solve
(Newton from the linear P^2 start) followed by K, D and B* at e = (8, -3) um, in a
subprocess of its own with a time limit (a blown-up factorisation cannot be
interrupted from Python). Prints the time, the fill of the factors (nnz(L + U)) and
the largest relative difference of force, flow, K, D, B* from the COLAMD result.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "agb_plant_sim"))

ORDERINGS = ("NATURAL", "MMD_ATA", "MMD_AT_PLUS_A", "COLAMD")
E = (8e-6, -3e-6)


def one(grid: str, lam: float, ordering: str) -> dict:
    """One configuration, in this process: times and results."""
    import numpy as np

    from agb_common.params import load
    from agb_plant_sim.bearing import GasBearing

    nt, nz = (int(v) for v in grid.split("x"))
    gb = GasBearing(load("bearing", {"grid.n_theta": nt, "grid.n_z": nz}))
    gb.solver.permc = ordering
    om = lam / gb.bearing_number(1.0)
    t0 = time.perf_counter()
    s = gb.static(*E, om, warm=False)
    t_static = time.perf_counter() - t0
    st = gb._last
    t0 = time.perf_counter()
    c = gb.coefficients(*E, om, static=s)
    t_coef = time.perf_counter() - t0
    vals = np.concatenate([s.force, [s.injected_total], c.K.ravel(), c.D.ravel(), c.B.ravel()])
    return {"grid": grid, "lambda": lam, "ordering": ordering, "static_s": t_static,
            "coefficients_s": t_coef, "newton_iterations": st.iterations,
            "fill": int(st.lu.L.nnz + st.lu.U.nnz), "n": gb.solver.n, "values": vals.tolist()}


def run(grid, lam, ordering, timeout):
    cmd = [sys.executable, __file__, "--one", grid, str(lam), ordering]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"grid": grid, "lambda": lam, "ordering": ordering, "timeout": timeout}
    if p.returncode:
        return {"grid": grid, "lambda": lam, "ordering": ordering, "error": p.stderr.strip()[-300:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--one", nargs=3)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--grids", default="96x24,192x48")
    ap.add_argument("--lambdas", default="0.1,1,10,100,1000")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], float(a.one[1]), a.one[2])))
        return
    import numpy as np
    rows = []
    print(f"load average {os.getloadavg()[0]:.2f}; time limit {a.timeout:.0f} s per configuration")
    print(f"{'grid':>7} {'Lambda':>7} {'ordering':>14} {'static':>9} {'K,D,B*':>9} {'its':>4} "
          f"{'fill':>9}  max rel. diff vs COLAMD")
    for grid in a.grids.split(","):
        for lam in (float(x) for x in a.lambdas.split(",")):
            res = {o: run(grid, lam, o, a.timeout) for o in ORDERINGS}
            ref = np.array(res["COLAMD"].get("values", []))
            for o in ORDERINGS:
                r = res[o]
                rows.append(r)
                if "timeout" in r:
                    print(f"{grid:>7} {lam:7g} {o:>14} {f"> {r['timeout']:g}s":>9}")
                    continue
                if "error" in r:
                    print(f"{grid:>7} {lam:7g} {o:>14} error: {r['error']}")
                    continue
                v = np.array(r["values"])
                d = (float(np.max(np.abs(v - ref) / np.maximum(np.abs(ref), 1e-12 * np.abs(ref).max())))
                     if ref.size else float("nan"))
                r["max_rel_diff_vs_colamd"] = d
                print(f"{grid:>7} {lam:7g} {o:>14} {r['static_s'] * 1e3:7.1f}ms {r['coefficients_s'] * 1e3:7.1f}ms "
                      f"{r['newton_iterations']:4d} {r['fill']:9d}  {d:.1e}", flush=True)
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

"""ROSS side of bench_rotor.py: run in the SIDE venv that has ``ross-rotordynamics``
(never a dependency of agb). Reads the agb rotor as JSON on stdin (element
properties, disc, bearing coefficients, speeds), builds the same rotor in ROSS 3
(Timoshenko shaft elements with shear, rotary inertia and gyroscopics, the disc,
the two bearings with the same K and D, the gas bearing's flexible housing as a point
mass linked by the film and supported to ground), times ``run_modal`` and ``run_campbell``
(BLAS threads pinned to 1) and prints one line ``ROSS_JSON {...}``: frequencies and
best-of-N times.

    .ross-venv/bin/python bench/ross_side.py < rig.json
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    import ross as rs


def build(spec):
    shaft = []
    for i, e in enumerate(spec["elements"]):
        mat = rs.Material(name=f"m{i}", rho=e["rho"], E=e["E"], G_s=e["G"])
        shaft.append(rs.ShaftElement(L=e["L"], idl=e["idia"], odl=e["od"], material=mat, n=i,
                                     shear_effects=True, rotary_inertia=True, gyroscopic=True))
    discs = [rs.DiskElement(n=d["node"], m=d["m"], Id=d["Id"], Ip=d["Ip"]) for d in spec["discs"]]
    # a flexible housing (agb's BearingSupport): a ROSS point mass after the shaft nodes,
    # the bearing's film linked to it (n_link) and a support bearing from it to ground
    housing = {sp["bearing"]: (len(shaft) + 1 + i, sp) for i, sp in enumerate(spec.get("supports", []))}
    brgs, masses = [], []
    for b in spec["bearings"]:
        (kxx, kxy), (kyx, kyy) = b["K"]
        (cxx, cxy), (cyx, cyy) = b["D"]
        link = housing.get(b.get("name"))
        brgs.append(rs.BearingElement(n=b["node"], kxx=kxx, kxy=kxy, kyx=kyx, kyy=kyy,
                                      cxx=cxx, cxy=cxy, cyx=cyx, cyy=cyy,
                                      n_link=None if link is None else link[0]))
    for n_pm, sp in housing.values():
        masses.append(rs.PointMass(n=n_pm, m=sp["m"]))
        brgs.append(rs.BearingElement(n=n_pm, kxx=sp["k"][0], kyy=sp["k"][1], cxx=sp["c"][0], cyy=sp["c"][1]))
    return rs.Rotor(shaft, discs, brgs, point_mass_elements=masses)


def best_of(fn, n, setup):
    """Best and median of ``n`` timed calls, ``setup`` (untimed) before each."""
    setup()
    fn()
    ts = []
    for _ in range(n):
        setup()
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.min(ts)), float(np.median(ts)), out


def main():
    spec = json.load(sys.stdin)
    nm = int(spec["n_modes"])
    W = float(spec["modal_speed"])
    speeds = np.asarray(spec["speeds"], float)
    rep_m, rep_c = int(spec.get("repeats_modal", 20)), int(spec.get("repeats_campbell", 3))
    t0 = time.perf_counter()
    rotor = build(spec)
    t_build = time.perf_counter() - t0
    # num_modes as ROSS's own run_campbell asks for nm frequencies: 2 (nm + 2)
    kw = dict(num_modes=2 * (nm + 2))
    # run_modal is memoised per speed (methodtools.lru_cache): cleared before every
    # timed call, so each call solves as a first call would
    clear = rotor.run_modal.cache_clear
    with contextlib.redirect_stdout(io.StringIO()):
        tm, tm_med, mod = best_of(lambda: rotor.run_modal(speed=W, **kw), rep_m, clear)
        tc, tc_med, camp = best_of(lambda: rotor.run_campbell(speeds, frequencies=nm), rep_c, clear)
    out = {"ross_version": rs.__version__, "numpy": np.__version__, "ndof": int(rotor.ndof),
           "dof_per_node": int(rotor.number_dof), "build_s": t_build,
           "modal_s": tm, "modal_median_s": tm_med, "modal_freq_hz": (mod.wd / (2 * np.pi)).tolist(),
           "modal_num_modes": kw["num_modes"],
           "campbell_s": tc, "campbell_median_s": tc_med,
           "campbell_freq_hz": (np.asarray(camp.wd) / (2 * np.pi)).tolist()}
    # one marked line: ROSS's ccp import prints REFPROP notices from C on stdout
    print("ROSS_JSON " + json.dumps(out))


if __name__ == "__main__":
    main()

"""Joint calibration of the rig model on the scoreboard's TRAINING rows
(bounded weighted nonlinear least squares, ``scipy.optimize.least_squares``).

Parameters (physically meaningful, uncertain; the thesis gives no value for any):

* ``h0``   radial clearance [um] (nominal 25 um, thesis Tab. 2.1: an as-built
  clearance; J1's CFD rows keep 25 um);
* ``n``    valve law exponent [-]: the injector conductance goes as
  ``(1 - u/uT)^n`` (bearing.yaml ``discharge.voltage_exponent``; n = 1 the
  thesis' linear regression, n = 3 a viscous pin-to-wall slot). It is the only
  parameter besides h0 that moves the ratio B*/K of the film: a perturbation
  of the orifice-film restrictor pair gives ``B*/K ~ (h0/3) |d ln Cd/du|``
  (the MRE gives 0.85-0.87 of that), independent of the supply pressure, of
  a Cd scale (B*/K within 4 % for scale 0.5) and of any support in series
  (``K_eq = K_f k_s/(K_f + k_s)``, ``B_eq = B_f k_s/(K_f + k_s)``); a feed-line
  restrictor in series with the valve LOWERS it by ``G_l/(G_l + G_o)``;
* ``kx``, ``ky``  stiffness of the gas bearing housing's support [N/m], vertical
  and horizontal (rotor/bearing_support.py; the housing stands on two adjustable
  aluminium mounts and a sub-plate, thesis Fig. 2.4);
* ``c``    damping of that support [N s/m], both directions (bolted joints).

Models (``MODELS``): ``valve_housing`` (all five), ``valve_housing_h0_nominal``
(the same with the nominal h0 = 25 um of bearing.yaml), ``valve_rigid`` (h0, n;
rigid housing), ``housing`` (h0, kx, ky, c; n = 1: the first fit of issue 8).

Fitted coordinates: h0 in um, n, log10 of the support values. Residuals: per
training row, (model - band centre) / band half-width for each end of a
range (the band taken as +-1 sigma). The held-out rows (targets.py, split
"held-out") were fixed before any fit and are only evaluated (by ``agb
validate`` once the set is in calibration.yaml). Intervals: 1-sigma from the
Jacobian at the optimum, cov = (J^T J)^-1 in the fitted coordinates (band =
1 sigma), and the same scaled by the reduced chi-square when it exceeds 1;
correlations from the same matrix. Every evaluation is appended to
``<out>/calibration_evaluations.jsonl``; a restarted fit re-uses the stored
evaluations (least_squares asks for the same points again), so a crash
loses nothing.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from . import studies as S
from .scoreboard import fit_residuals, value_of
from .targets import TARGETS

__all__ = ["calibrate", "overrides_for", "PARAMS", "MODELS", "physical"]

#: name -> (x0, lower, upper, x_scale, description)
PARAMS = {
    "h0_um": (30.0, 20.0, 45.0, 2.0, "radial clearance [um]"),
    "n": (1.5, 1.0, 3.0, 0.3, "valve law exponent [-]"),
    "log10_kx": (7.0, 6.3, 9.0, 0.2, "housing support stiffness X [log10 N/m]"),
    "log10_ky": (6.9, 6.3, 9.0, 0.2, "housing support stiffness Y [log10 N/m]"),
    "log10_c": (3.1, 0.0, 4.5, 0.3, "housing support damping [log10 N s/m]"),
}
MODELS = {
    "valve_housing": ("h0_um", "n", "log10_kx", "log10_ky", "log10_c"),
    "valve_housing_h0_nominal": ("n", "log10_kx", "log10_ky", "log10_c"),
    "valve_rigid": ("h0_um", "n"),
    "housing": ("h0_um", "log10_kx", "log10_ky", "log10_c"),
}
HOUSING_MASS = 1.5     # kg, estimated (rotor.yaml gas_bearing.support.mass), not fitted
FIT_STUDIES = ("modal_7bar", "j4_open_loop")


def overrides_for(names, x) -> dict:
    """Per-file overrides for the parameter vector ``x`` (coordinates of ``names``)."""
    v = dict(zip(names, (float(a) for a in x)))
    bearing = [f"bearing.clearance={v['h0_um'] * 1e-6!r}"] if "h0_um" in v else []
    if "n" in v:
        bearing.append(f"discharge.voltage_exponent={v['n']!r}")
    out = {"bearing": bearing}
    if "log10_kx" in v:
        c = 10 ** v["log10_c"]
        out["rotor"] = ["gas_bearing.support.enabled=true", f"gas_bearing.support.mass={HOUSING_MASS!r}",
                        f"gas_bearing.support.kx={10 ** v['log10_kx']!r}",
                        f"gas_bearing.support.ky={10 ** v['log10_ky']!r}",
                        f"gas_bearing.support.cx={c!r}", f"gas_bearing.support.cy={c!r}"]
    return out


def _quantities(names, x) -> dict:
    q = {}
    with S.using(overrides_for(names, x)):
        for name in FIT_STUDIES:
            r = S.STUDIES[name][0]()
            r.pop("curves", None)
            q.update(r)
    return q


def residuals(q: dict, split: str = "train"):
    """(residual vector, row id per entry) of the rows of ``split``."""
    out, ids = [], []
    for t in TARGETS:
        if t.split != split:
            continue
        rs = fit_residuals(t, value_of(t, q))
        out += rs
        ids += [t.id] * len(rs)
    return np.array(out, float), ids


def physical(names, x, sd) -> dict:
    """name -> (value, sd in the fitted coordinate, lo, hi) in physical units."""
    out = {}
    for i, k in enumerate(names):
        if k.startswith("log10_"):
            out[k[6:]] = (10 ** x[i], sd[i], 10 ** (x[i] - sd[i]), 10 ** (x[i] + sd[i]))
        else:
            out[k] = (x[i], sd[i], x[i] - sd[i], x[i] + sd[i])
    return out


def _key(model, x):
    return model + ":" + ",".join(f"{v:.12g}" for v in x)


def calibrate(out: Path, model: str = "valve_housing", x0=None, max_nfev: int = 80) -> dict:
    import os

    from scipy.optimize import least_squares

    from agb_plant_sim.calibration import CALIBRATION_ENV
    if model not in MODELS:
        raise ValueError(f"unknown calibration model {model!r} (have {', '.join(MODELS)})")
    names = MODELS[model]
    x0 = np.array([PARAMS[k][0] for k in names] if x0 is None else x0, float)
    lo = np.array([PARAMS[k][1] for k in names])
    hi = np.array([PARAMS[k][2] for k in names])
    xs = np.array([PARAMS[k][3] for k in names])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "calibration_evaluations.jsonl"
    memo = {}
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                d = json.loads(line)
            except json.JSONDecodeError:        # a line cut by a crash
                continue
            if d.get("model") == model:
                memo[_key(model, d["x"])] = np.array(d["r"], float)
    os.environ[CALIBRATION_ENV] = "nominal"
    t0 = time.perf_counter()
    n = [0, 0]

    def fun(x):
        k = _key(model, x)
        n[0] += 1
        if k in memo:
            r = memo[k]
        else:
            n[1] += 1
            r, _ = residuals(_quantities(names, x))
            memo[k] = r
            with log.open("a") as fh:
                fh.write(json.dumps({"model": model, "x": [float(v) for v in x],
                                     "cost": float(0.5 * r @ r), "r": r.tolist()}) + "\n")
        print(f"\rcalibrate {model}: evaluation {n[0]:3d} ({n[1]} computed) cost {0.5 * r @ r:9.4f} "
              f"x {np.round(x, 3)} {time.perf_counter() - t0:6.0f}s", end="", flush=True)
        return r

    sol = least_squares(fun, x0, bounds=(lo, hi), x_scale=xs, diff_step=1e-3,
                        max_nfev=max_nfev, xtol=1e-3, ftol=1e-4)
    print()
    J = sol.jac
    m, p = J.shape
    cov = np.linalg.pinv(J.T @ J)
    sd = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sd, sd)
    chi2 = float(2 * sol.cost / max(m - p, 1))
    sd_scaled = sd * math.sqrt(max(chi2, 1.0))
    q = _quantities(names, sol.x)
    r_train, ids_train = residuals(q)
    x = sol.x
    phys = physical(names, x, sd)
    at_bound = [k for k, v, a, b in zip(names, x, lo, hi) if min(v - a, b - v) < 1e-3 * (b - a)]
    res = {"model": model, "x": x, "names": names, "sd_x": sd, "sd_x_scaled": sd_scaled, "corr": corr,
           "physical": phys, "physical_scaled": physical(names, x, sd_scaled), "reduced_chi2": chi2,
           "cost": float(sol.cost), "nfev": int(sol.nfev), "status": int(sol.status), "at_bound": at_bound,
           "n_residuals": m, "train_residuals": dict(zip([f"{a}#{k}" for k, a in enumerate(ids_train)], r_train)),
           "rms_train": float(np.sqrt(np.mean(r_train ** 2))), "overrides": overrides_for(names, x),
           "quantities": q, "seconds": time.perf_counter() - t0}
    lines = [f"calibration {model}: {sol.nfev} evaluations, cost {sol.cost:.4f} ({m} residuals, {p} parameters), "
             f"rms train residual {res['rms_train']:.3f}, reduced chi2 {chi2:.3f}"
             + (f"; at a bound: {', '.join(at_bound)}" if at_bound else "")]
    for k, (v, s, a, b) in phys.items():
        lines.append(f"  {k:<8} {v:11.4g}   1-sigma [{a:.4g}, {b:.4g}]   (sd in fitted coordinate {s:.3g})")
    lines.append("  correlation (" + ", ".join(names) + "):")
    lines += ["   " + " ".join(f"{c:6.2f}" for c in row) for row in corr]
    lines.append("  training residuals (band half-widths): " + ", ".join(
        f"{k.split('#')[0]} {v:+.2f}" for k, v in res["train_residuals"].items()))
    res["text"] = "\n".join(lines)
    (out / f"calibration_{model}.json").write_text(json.dumps(
        {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in res.items()}, default=float, indent=1))
    return res

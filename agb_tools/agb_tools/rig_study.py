"""One operating point of the rig for a parameter study (``agb sweep``): the
critical speeds of the rotor on the MRE gas bearing, and the closed-loop
damping and gain margins of a PID on the full linear model. Pure
numpy/scipy (no rclpy), so Dask workers can run it.

Model, per bearing point (clearance, supply pressure, bias, any bearing.yaml
or rotor.yaml key): the plant's rig (``plant.yaml`` ``fe_linear`` rotor and
bearing overrides with the calibration in force, as ``fe_plant.linearised_rig``
builds it) with the sweep's overrides on top. The MRE bearing is linearised
about its static equilibrium under the rotor's weight share at the speeds
``speeds_rpm`` (synchronous K, D and B*), linear in speed between them
(the coefficients change by a few per cent over 0-12,000 rpm, table.py).

* **critical speeds**: the 1X crossings of the first ``n_modes`` damped
  branches of the Campbell diagram over 0 to the top speed
  (:func:`agb_plant_sim.rotor.campbell.campbell`, reduced basis with its error
  check), with the damping ratio of the mode there;
* **closed loop**: the full model (144/148 states) at ``design_speed_rpm``,
  ZOH at Ts, closed by the discrete PID exactly as ``pid.py`` runs it
  (``root_locus.pid_discrete_matrix``: filtered derivative, integral, no
  saturation, no valves). Reported: the largest growth rate ln|z|/Ts of
  the closed-loop poles [1/s], stable when it is below ``growth_tol``
  (0.1 1/s: an e-fold in 10 s, longer than any run-up; the FE rotor has no
  structural damping, its high modes sit on the imaginary axis to ζ ~ 1e-11,
  and the feedback moves some of them to growth rates of ~1e-3 1/s, which
  is round-off and model idealisation, not the loop's stability); the
  damping ratio and frequency of the closed-loop poles nearest to the first
  two open-loop modes at that speed (the rotor-bearing modes the controller
  is there to damp; s = ln z / Ts), with the open-loop ones beside them;
* **gain margins**: the factors k by which both channels' gains (kp, ki, kd
  together) can be multiplied before the closed loop goes unstable, up
  (``gm_up``) and down (``gm_down``), by bisection in log k within
  [1/``gm_span``, ``gm_span``] (``gm_steps`` halvings: resolution
  ``log2(gm_span) / 2**gm_steps`` octaves); ``inf`` / ``0`` when the loop is
  stable over the whole span that way, NaN when the nominal loop is unstable.

The bearing solution is the costly part (about 0.3 s a speed here), the
gains are cheap: :func:`evaluate_group` solves one bearing point and then
every gain point that shares it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["StudySettings", "BearingPoint", "solve_bearing_point", "closed_loop", "evaluate_group",
           "ROTOR_PREFIX", "BEARING_PREFIX", "GAIN_NAMES"]

RPM = 2 * math.pi / 60
ROTOR_PREFIX, BEARING_PREFIX = "rotor:", "bearing:"
GAIN_NAMES = ("kp", "ki", "kd")
#: short names of the usual bearing parameters (bearing.yaml keys)
ALIASES = {"clearance": "bearing:bearing.clearance",
           "supply_pressure": "bearing:injection.supply_pressure",
           "bias_voltage": "bearing:actuation.bias_voltage"}


@dataclass(frozen=True)
class StudySettings:
    speeds_rpm: tuple = (0.0, 4000.0, 8000.0, 12000.0)   # where the bearing is linearised
    campbell_points: int = 25                            # speeds of the Campbell grid, 0 .. top
    n_modes: int = 4                                     # Campbell branches searched for 1X crossings
    design_speed_rpm: float = 8000.0                     # closed-loop analysis speed (J4: between the criticals)
    controller: str = "pid_retuned"                      # base gains: this section of controller.yaml
    gm_span: float = 16.0
    gm_steps: int = 6
    growth_tol: float = 0.1                              # [1/s] a pole growing slower counts as stable (doc)


@dataclass
class BearingPoint:
    """The linearised rig at one bearing point."""
    model: Any                    # RotorModel with the tabulated MRE bearing
    speeds_rpm: np.ndarray
    K: np.ndarray                 # [n, 2, 2]
    D: np.ndarray
    B: np.ndarray                 # B* [n, 2, 2] N/V
    eccentricity: np.ndarray      # equilibrium eX/h0 per speed
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    def at(self, rpm: float):
        s = self.speeds_rpm

        def lin(a):
            return np.array([np.interp(rpm, s, a[:, i, j]) for i in range(2) for j in range(2)]).reshape(2, 2)
        return lin(self.K), lin(self.D), lin(self.B)


def split_overrides(point: dict) -> tuple[list[str], list[str], dict]:
    """(rotor overrides, bearing overrides, gains) of a point's parameters."""
    rotor, bearing, gains = [], [], {}
    for name, v in point.items():
        name = ALIASES.get(name, name)
        if name in GAIN_NAMES:
            gains[name] = v
        elif name.startswith(ROTOR_PREFIX):
            rotor.append(f"{name[len(ROTOR_PREFIX):]}={v!r}")
        elif name.startswith(BEARING_PREFIX):
            bearing.append(f"{name[len(BEARING_PREFIX):]}={v!r}")
        else:
            raise ValueError(f"unknown sweep parameter {name!r}: use {', '.join(ALIASES)}, {', '.join(GAIN_NAMES)}, "
                             f"or {BEARING_PREFIX}KEY / {ROTOR_PREFIX}KEY of bearing.yaml / rotor.yaml")
    return rotor, bearing, gains


def solve_bearing_point(rotor_overrides, bearing_overrides, st: StudySettings) -> BearingPoint:
    """The rig (plant.yaml fe_linear + calibration + these overrides) with the MRE
    bearing linearised at ``st.speeds_rpm``."""
    from agb_common.params import load
    from agb_plant_sim.bearing.model import GasBearing
    from agb_plant_sim.rotor import TableBearing
    from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load

    t0 = time.perf_counter()
    fe = load("agb_plant_sim:plant").section("fe_linear")
    rp = load("agb_plant_sim:rotor", list(fe.strings("rotor_overrides")) + list(rotor_overrides))
    bp = load("agb_plant_sim:bearing", list(fe.strings("bearing_overrides")) + list(bearing_overrides))
    gb = GasBearing(bp)
    rig = build_rig(rp)
    w = gas_bearing_static_load(rig)
    speeds = np.asarray(sorted(st.speeds_rpm), float)
    ks, ds, bs, ecc = [], [], [], []
    e0 = (0.0, 0.0)
    for rpm in speeds:
        eq = gb.equilibrium(w, 0.0, rpm * RPM, e0=e0)
        c = gb.coefficients(eq.eX, eq.eY, rpm * RPM, static=eq.static)
        e0 = (eq.eX, eq.eY)
        ks.append(c.K)
        ds.append(c.D)
        bs.append(c.B)
        ecc.append(math.hypot(eq.eX, eq.eY) / gb.h0)
    K, D, B = np.array(ks), np.array(ds), np.array(bs)
    tb = TableBearing(node=rp.int("gas_bearing.node"), speeds=speeds * RPM, K=K, D=D)
    model = build_rig(rp, gas_bearing=tb)
    return BearingPoint(model, speeds, K, D, B, np.array(ecc), time.perf_counter() - t0)


def critical_speeds(bp: BearingPoint, st: StudySettings) -> list[dict]:
    from agb_plant_sim.rotor.campbell import campbell
    grid = np.linspace(0.0, float(bp.speeds_rpm[-1]), st.campbell_points)
    return campbell(bp.model, grid, n_modes=st.n_modes).critical


def _loop(bp: BearingPoint, st: StudySettings, ts: float):
    from agb_common.discretize import zoh
    from agb_plant_sim.rotor.rig import state_space
    K, D, Bs = bp.at(st.design_speed_rpm)
    A, B, C = state_space(bp.model, st.design_speed_rpm * RPM, K, D, Bstar=Bs)
    F, G = zoh(A, B, ts)
    from agb_controller.root_locus import first_modes
    return F, G, C, first_modes(np.linalg.eigvals(A), 2)


def closed_loop(F, G, C, gains: dict, cutoff_hz: float, ts: float, st: StudySettings, ol_modes) -> dict:
    """Stability, least damping and gain margins of the PID loop (module doc)."""
    from agb_controller.root_locus import pid_discrete_matrix

    def growth_and_poles(k):
        M = pid_discrete_matrix(F, G, C, k * gains["kp"], k * gains["ki"], k * gains["kd"], cutoff_hz, ts)
        z = np.linalg.eigvals(M)
        return float(np.log(np.abs(z).max()) / ts), z

    def stable(k):
        return growth_and_poles(k)[0] < st.growth_tol

    growth, z = growth_and_poles(1.0)
    s = np.log(z[np.abs(z) > 0].astype(complex)) / ts
    s = s[s.imag > 0]
    out = {"cl_stable": growth < st.growth_tol, "cl_max_growth": growth}
    for i, lam in enumerate(ol_modes[:2]):
        c = s[np.argmin(np.abs(s - lam))] if s.size else complex(math.nan)
        out[f"cl_zeta{i + 1}"] = float(-c.real / abs(c))
        out[f"cl_fn{i + 1}_hz"] = float(c.imag / (2 * math.pi))
    if not out["cl_stable"]:
        out.update(gm_up=math.nan, gm_down=math.nan)
        return out
    lg = math.log2(st.gm_span)
    for key, sign in (("gm_up", 1.0), ("gm_down", -1.0)):
        edge = 2 ** (sign * lg)
        if stable(edge):
            out[key] = math.inf if sign > 0 else 0.0       # stable across the whole span
            continue
        a, b = 0.0, lg                                     # stable at 2**(sign*a), unstable at 2**(sign*b)
        for _ in range(st.gm_steps):
            m = 0.5 * (a + b)
            if stable(2 ** (sign * m)):
                a = m
            else:
                b = m
        out[key] = float(2 ** (sign * a))                  # the largest factor known stable
    return out


def evaluate_group(bearing_key: dict, points: list[dict], st: StudySettings) -> list[dict]:
    """Every point of ``points`` (dicts of parameters, all sharing the bearing
    parameters ``bearing_key``): one bearing solution, then each point's gains.
    Returns one row per point (its parameters, results, seconds); a point whose
    bearing has no equilibrium gets ``error`` and NaN results."""
    from agb_common.params import load
    rotor_ov, bearing_ov, _ = split_overrides(bearing_key)
    cp = load("agb_controller:controller")
    ts = cp.float("sample_time", positive=True)
    base = {g: np.array(cp.floats(f"{st.controller}.{g}", 2)) for g in GAIN_NAMES}
    cutoff = cp.float(f"{st.controller}.derivative_cutoff", positive=True)
    rows = []
    t0 = time.perf_counter()
    try:
        bp = solve_bearing_point(rotor_ov, bearing_ov, st)
        crit = critical_speeds(bp, st)
        F, G, C, ol = _loop(bp, st, ts)
        shared = {"bearing_seconds": bp.seconds, "eccentricity_design": float(np.interp(
            st.design_speed_rpm, bp.speeds_rpm, bp.eccentricity)),
            "K_xx_design": float(bp.at(st.design_speed_rpm)[0][0, 0])}
        for i, lam in enumerate(ol[:2]):
            shared[f"ol_zeta{i + 1}"] = float(-lam.real / abs(lam))
            shared[f"ol_fn{i + 1}_hz"] = float(lam.imag / (2 * math.pi))
        for i in range(2):
            c = crit[i] if i < len(crit) else None
            shared[f"crit{i + 1}_rpm"] = c["rpm"] if c else math.nan
            shared[f"crit{i + 1}_zeta"] = c["zeta"] if c else math.nan
        error = ""
    except Exception as exc:          # no equilibrium, singular model...: a row that says why
        shared, error, F = {}, " ".join(f"{type(exc).__name__}: {exc}".split())[:300], None
    t_shared = time.perf_counter() - t0
    for p in points:
        t1 = time.perf_counter()
        _, _, g = split_overrides(p)
        gains = {k: np.broadcast_to(np.asarray(g.get(k, base[k]), float), (2,)).copy() for k in GAIN_NAMES}
        row: dict[str, Any] = dict(shared)
        if F is not None:
            row.update(closed_loop(F, G, C, gains, cutoff, ts, st, ol))
        row["error"] = error
        row["seconds"] = time.perf_counter() - t1 + t_shared / len(points)
        rows.append(row)
    return rows

"""``GasBearing``: the active gas bearing built from ``bearing.yaml``.

Public API (stable; SI units, X down, Y at theta = 90 deg, forces on the journal):

    gb = GasBearing.from_params(load("bearing", overrides))   # or GasBearing(overrides=[...])
    s  = gb.static(eX, eY, omega, voltages=None)              # StaticResult
    q  = gb.equilibrium(load_x, load_y, omega, voltages=None) # Equilibrium (q.eX, q.eY, q.static)
    c  = gb.coefficients(eX, eY, omega, whirl_ratio=1.0, voltages=None)  # Coefficients (K, D, B)

``omega`` is the journal speed in rad/s. ``voltages``: None (bias on every
injector), a scalar, a sequence in the order bottom, top, left, right, or a
dict by injector name; closed injectors (``open: false``) ignore theirs.

Inputs are checked at these entry points, each error one line naming the
input (``BearingInputError``, a ValueError): displacements finite, and
``|e| < h0`` checked analytically (the thinnest film h0 - |e| lies between
grid points in general; ``ContactError``); speed and whirl finite with a
bearing number up to ``solver.max_bearing_number``; voltages finite in
[-u_closed, 2 u_closed] (outside [0, u_closed] the injector is fully open /
closed: clipped); loads finite and below a generous bound on any film force,
(L D) max(ps, pa) (1 + Lambda).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agb_common.params import Params, ParamError, load

from .equilibrium import solve_equilibrium
from .grid import Grid
from .injection import CdModel, Orifice, cell_weights
from .perturbation import actuator_sensitivity, impedance
from .reynolds import ContactError, FilmSolver, FilmState

__all__ = ["GasBearing", "StaticResult", "Equilibrium", "Coefficients", "INJECTORS", "rpm_to_rad",
           "BearingInputError", "ContactError"]


class BearingInputError(ValueError):
    """A numeric input of the bearing API is non-finite or outside its range."""


def _number(name: str, v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise BearingInputError(f"{name} must be a number, got {v!r}") from None

INJECTORS = ("bottom", "top", "left", "right")


def rpm_to_rad(rpm: float) -> float:
    return float(rpm) * np.pi / 30.0


@dataclass
class StaticResult:
    """Steady film at (eX, eY, omega). ``force`` (FX, FY) N on the journal;
    ``load_capacity`` = |F|; ``attitude_deg``: angle from the load line
    (-F) to the line of centres (e), positive in the rotation direction;
    ``injected`` kg/s per injector name; ``edge_outflow`` kg/s at both edges;
    ``pressure`` absolute Pa on the full (nz, nt) grid at ``theta``, ``z``."""
    eX: float
    eY: float
    omega: float
    force: np.ndarray
    load_capacity: float
    attitude_deg: float
    injected: dict
    edge_outflow: float
    cd: dict
    voltages: dict
    iterations: int
    theta: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    pressure: np.ndarray = field(repr=False)
    state: FilmState = field(repr=False, default=None)

    @property
    def injected_total(self) -> float:
        return float(sum(self.injected.values()))

    def to_dict(self, with_field: bool = False) -> dict:
        d = dict(eX=self.eX, eY=self.eY, omega=self.omega, rpm=self.omega * 30 / np.pi,
                 FX=float(self.force[0]), FY=float(self.force[1]),
                 load_capacity=self.load_capacity, attitude_deg=self.attitude_deg,
                 injected_kg_s=self.injected, injected_total_kg_s=self.injected_total,
                 edge_outflow_kg_s=self.edge_outflow, cd=self.cd, voltages=self.voltages,
                 newton_iterations=self.iterations,
                 p_max=float(self.pressure.max()), p_min=float(self.pressure.min()))
        if with_field:
            d.update(theta=self.theta, z=self.z, pressure=self.pressure)
        return d


@dataclass
class Equilibrium:
    """Journal equilibrium: displacement (eX, eY) m under ``load`` (N, +X
    down), Newton ``iterations``, the ``static`` solution there, clearance h0."""
    eX: float
    eY: float
    load: np.ndarray
    iterations: int
    static: StaticResult
    h0: float = float("nan")

    @property
    def eccentricity_ratio(self) -> float:
        return float(np.hypot(self.eX, self.eY) / self.h0)

    def to_dict(self) -> dict:
        return dict(eX=self.eX, eY=self.eY, eccentricity_ratio=self.eccentricity_ratio, load=self.load,
                    iterations=self.iterations, static=self.static.to_dict())


@dataclass
class Coefficients:
    """K (N/m), D (N s/m) with -dF = K de + D de_dot (F on the journal);
    B (2x2, N/V) = dF/d(ux, uy) for the differential pairs; B_injector (2x4,
    N/V) = dF/du_i in the order bottom, top, left, right (0 for closed ones)."""
    K: np.ndarray
    D: np.ndarray
    B: np.ndarray
    B_injector: np.ndarray
    whirl: float
    static: StaticResult

    def to_dict(self) -> dict:
        return dict(K=self.K, D=self.D, B=self.B, B_injector=self.B_injector,
                    whirl_rad_s=self.whirl, static=self.static.to_dict())


class GasBearing:
    """Active gas bearing model (pure numpy/scipy)."""

    def __init__(self, params: Params | None = None, overrides=None):
        if params is None:
            params = load("bearing", overrides)
        elif overrides:
            params = params.with_overrides(overrides)
        self.params = params
        p = params
        self.D = p.float("bearing.diameter", positive=True)
        self.R = self.D / 2
        self.L = p.float("bearing.length", positive=True)
        self.h0 = p.float("bearing.clearance", positive=True)
        self.mu = p.float("bearing.viscosity", positive=True)
        self.pa = p.float("bearing.ambient_pressure", positive=True)
        self.rt = p.float("bearing.gas_constant", positive=True) * p.float("bearing.temperature", positive=True)
        inj = p.section("injection")
        self.profile = inj.str("profile", choices=("cylindrical", "annular"))
        self.r0 = inj.float("orifice_diameter", positive=True) / 2
        self.ri = inj.float("pin_diameter", positive=True) / 2
        if self.profile == "annular" and not self.ri < self.r0:
            raise ParamError(p.source, "injection.pin_diameter", "must be smaller than orifice_diameter")
        self.l0 = inj.float("feeding_length", positive=True)
        zfrac = inj.float("axial_position", lo=0.0, hi=1.0)
        ps_default = inj.float("supply_pressure", positive=True)
        ref = inj.str("supply_pressure_reference", choices=("absolute", "gauge"))
        enabled = inj.bool("enabled")
        dis = p.section("discharge")
        self.cd_model = CdModel(kind=dis.str("model", choices=("eu", "constant", "pressure", "unity")),
                                c0=dis.float("constant", nonnegative=True),
                                u_closed=dis.float("closed_voltage", positive=True),
                                eu_pressure_scaling=dis.bool("eu_pressure_scaling"),
                                eu_reference_pressure=dis.float("eu_reference_pressure", positive=True),
                                eu_fit_max_voltage=dis.float("eu_fit_max_voltage", positive=True),
                                u_exponent=dis.float("voltage_exponent", 1.0, lo=1.0, hi=4.0))
        self.eu_percent = dis.bool("eu_in_percent")
        self.cd_scale = dis.float("scale", nonnegative=True)
        act = p.section("actuation")
        self.bias = act.float("bias_voltage")
        self.S = np.zeros((4, 2))
        for col, key in ((0, "x_pair"), (1, "y_pair")):
            sec = act.section(key)
            for name in sec:
                if name not in INJECTORS:
                    raise ParamError(p.source, f"actuation.{key}.{name}", f"unknown injector (use {INJECTORS})")
                self.S[INJECTORS.index(name), col] = sec.float(name)
        self.weight_share = p.float("load.weight_share")
        # injectors
        self.orifices, self.open_idx, self.ps_nominal = [], [], []
        for i, name in enumerate(INJECTORS):
            s = inj.section(f"injectors.{name}")
            if not (enabled and s.bool("open")):
                continue
            psn = s.get_any("supply_pressure", None)
            psn = ps_default if psn is None else s.float("supply_pressure", positive=True)
            self.orifices.append(Orifice(name, np.deg2rad(s.float("angle_deg")), zfrac * self.L,
                                         self.r0, self.ri, self.profile))
            self.open_idx.append(i)
            self.ps_nominal.append(psn)
        self.ps_nominal = np.array(self.ps_nominal)
        self.ps_abs = self.ps_nominal + (self.pa if ref == "gauge" else 0.0)
        if np.any(self.ps_abs <= self.pa):
            raise ParamError(p.source, "injection.supply_pressure", "absolute supply pressure must exceed ambient")
        # grid + solver
        g = p.section("grid")
        half = g.bool("half")
        if half and self.orifices and any(abs(o.z - self.L / 2) > 1e-12 for o in self.orifices):
            raise ParamError(p.source, "grid.half", "mid-plane symmetry needs the orifices at mid-length")
        self.grid = Grid.build(g.int("n_theta", lo=8), g.int("n_z", lo=4), self.L / self.R,
                               [o.angle for o in self.orifices], self.r0 / self.R,
                               cluster_amp=g.float("cluster_amp", nonnegative=True),
                               cluster_width=g.float("cluster_width", positive=True), half=half)
        nsub = g.int("subsamples", lo=1)
        W = [cell_weights(self.grid, self.R, o, nsub) for o in self.orifices]
        W = np.array(W) if W else np.zeros((0, self.grid.n))
        self.solver = FilmSolver(self.grid, self.R, self.h0, self.mu, self.pa, self.rt, self.l0, W)
        sv = p.section("solver")
        self.tol = sv.float("tolerance", positive=True)
        self.maxit = sv.int("max_iterations", lo=1)
        self.max_lambda = sv.float("max_bearing_number", positive=True)
        self.max_omega = self.max_lambda * self.pa * self.h0 ** 2 / (6 * self.mu * self.R ** 2)
        self._last = None

    @classmethod
    def from_params(cls, params: Params) -> GasBearing:
        return cls(params)

    def with_overrides(self, overrides) -> GasBearing:
        return GasBearing(self.params.with_overrides(overrides))

    # ----------------------------------------------------------------- helpers
    def bearing_number(self, omega: float) -> float:
        return 6 * self.mu * omega * self.R ** 2 / (self.pa * self.h0 ** 2)

    def voltages_array(self, voltages) -> np.ndarray:
        if voltages is None:
            return np.full(4, self.bias)
        if isinstance(voltages, dict):
            out = np.full(4, self.bias)
            for k, v in voltages.items():
                if k not in INJECTORS:
                    raise ValueError(f"unknown injector {k!r} (use {INJECTORS})")
                out[INJECTORS.index(k)] = float(v)
        else:
            v = np.asarray(voltages, float)
            if v.ndim == 0:
                out = np.full(4, float(v))
            elif v.shape != (4,):
                raise ValueError("voltages: give 4 values in the order bottom, top, left, right")
            else:
                out = v
        uT = self.cd_model.u_closed
        for name, u in zip(INJECTORS, out):
            if not -uT <= u <= 2 * uT:                   # False for nan
                raise BearingInputError(f"voltage of the {name} injector must be finite and in "
                                        f"[{-uT:g}, {2 * uT:g}] V (clipped to [0, {uT:g}]), got {u}")
        return out

    def _check_motion(self, eX, eY, omega, whirl=None) -> tuple[float, float, float]:
        """Finite displacement inside the clearance, speed (and whirl) within the
        bearing-number range; returns them as floats."""
        eX, eY = _number("journal displacement eX [m]", eX), _number("journal displacement eY [m]", eY)
        for name, v in (("eX", eX), ("eY", eY)):
            if not math.isfinite(v):
                raise BearingInputError(f"journal displacement {name} must be finite [m], got {v!r}")
        e = math.hypot(eX, eY)
        if e >= self.h0:
            raise ContactError(f"journal touches the sleeve: |e| = {e:.6g} m >= clearance h0 = {self.h0:.6g} m "
                               f"(minimum film h0 - |e| = {self.h0 - e:.3g} m at "
                               f"{math.degrees(math.atan2(eY, eX)):.2f} deg)")
        w = self.max_omega
        for name, v in (("speed omega", omega), ("whirl frequency", whirl)):
            if v is None:
                continue
            if not -w <= _number(name, v) <= w:
                raise BearingInputError(f"{name} must be finite and within +-{w:.6g} rad/s (bearing number "
                                        f"<= solver.max_bearing_number = {self.max_lambda:g}), got {v!r}")
        return eX, eY, _number("speed omega", omega)

    def _cd(self, eX, eY, volts):
        """Cd and derivatives for the open orifices: (cd, dcd/deX, dcd/deY, dcd/du)."""
        n = len(self.orifices)
        cd, dx, dy, du = (np.zeros(n) for _ in range(4))
        for k, (o, i) in enumerate(zip(self.orifices, self.open_idx)):
            c, s = np.cos(o.angle), np.sin(o.angle)
            e_pct = -100.0 * (eX * c + eY * s) / self.h0
            scale = 1.0 if self.eu_percent else 0.01
            val, de, dv = self.cd_model(self.ps_nominal[k], e_pct * scale, volts[i])
            m = self.cd_scale
            cd[k], du[k] = m * val, m * dv
            dx[k] = m * de * scale * (-100.0 * c / self.h0)
            dy[k] = m * de * scale * (-100.0 * s / self.h0)
        return cd, dx, dy, du

    # -------------------------------------------------------------------- API
    def static(self, eX: float, eY: float, omega: float, voltages=None, warm: bool = True) -> StaticResult:
        """Steady film at journal displacement (eX, eY) m and speed omega rad/s."""
        eX, eY, omega = self._check_motion(eX, eY, omega)
        volts = self.voltages_array(voltages)
        cd, *_ = self._cd(eX, eY, volts)
        g = self.solver.src_scale * cd
        ps = self.ps_abs / self.pa
        P0 = None
        if warm and self._last is not None and np.all(self._last.g > 0) == np.all(g > 0):
            P0 = self._last.P
        try:
            st = self.solver.solve(eX, eY, self.bearing_number(omega), g, ps, P0=P0,
                                   tol=self.tol, maxit=self.maxit)
        except Exception:
            if P0 is None:
                raise
            st = self.solver.solve(eX, eY, self.bearing_number(omega), g, ps, P0=None,
                                   tol=self.tol, maxit=self.maxit)
        self._last = st
        return self._result(st, omega, volts, cd)

    def _result(self, st, omega, volts, cd):
        F = st.force
        e = np.array([st.ex, st.ey])
        Wl = -F
        if np.linalg.norm(e) > 0 and np.linalg.norm(Wl) > 0:
            att = np.degrees(np.arctan2(Wl[0] * e[1] - Wl[1] * e[0], Wl @ e))
            if omega < 0:
                att = -att
        else:
            att = float("nan")
        inj = {n: 0.0 for n in INJECTORS}
        cds = {n: 0.0 for n in INJECTORS}
        for k, i in enumerate(self.open_idx):
            inj[INJECTORS[i]] = float(st.inj_flow[k])
            cds[INJECTORS[i]] = float(cd[k])
        grid = self.grid
        P = st.P * self.pa
        z = grid.zc * self.R
        if grid.half:
            P = np.vstack([P, P[::-1]])
            z = np.concatenate([z, self.L - z[::-1]])
        return StaticResult(float(st.ex), float(st.ey), float(omega), F.copy(), float(np.linalg.norm(F)),
                            float(att), inj, float(st.edge_flow), cds,
                            {n: float(v) for n, v in zip(INJECTORS, volts)}, st.iterations,
                            grid.tc.copy(), z, P, st)

    def coefficients(self, eX: float, eY: float, omega: float, whirl_ratio: float = 1.0,
                     voltages=None, whirl: float | None = None, static: StaticResult | None = None) -> Coefficients:
        """K, D at whirl frequency ``whirl`` (rad/s; default whirl_ratio * omega)
        and B* at (eX, eY, omega). Synchronous by default (thesis §3.1)."""
        if whirl is None and not math.isfinite(_number("whirl_ratio", whirl_ratio)):
            raise BearingInputError(f"whirl_ratio must be finite, got {whirl_ratio!r}")
        eX, eY, omega = self._check_motion(eX, eY, omega, whirl_ratio * omega if whirl is None else whirl)
        volts = self.voltages_array(voltages)
        s = static if static is not None else self.static(eX, eY, omega, volts)
        st = s.state
        cd, dx, dy, du = self._cd(eX, eY, volts)
        sc = self.solver.src_scale
        dg_de = np.stack([sc * dx, sc * dy], axis=1) if len(cd) else None
        w = float(whirl_ratio * omega if whirl is None else whirl)
        K, D = impedance(self.solver, st, w, dg_de)
        Bi = np.zeros((2, 4))
        if len(cd):
            Bi[:, self.open_idx] = actuator_sensitivity(self.solver, st, sc * du)
        return Coefficients(K, D, Bi @ self.S, Bi, w, s)

    def equilibrium(self, load_x: float | None = None, load_y: float = 0.0, omega: float = 0.0,
                    voltages=None, e0=(0.0, 0.0), tol: float = 1e-7) -> Equilibrium:
        """Journal position where film force + load = 0 (load in N along +X,
        +Y; load_x defaults to load.weight_share)."""
        Wl = np.array([self.weight_share if load_x is None else load_x, load_y], float)
        self._check_motion(float(e0[0]), float(e0[1]), omega)
        p_top = max(float(np.max(self.ps_abs, initial=self.pa)), self.pa)
        w_max = self.L * self.D * p_top * (1.0 + self.bearing_number(abs(omega)))
        if not np.linalg.norm(Wl) <= w_max:                 # False for nan
            raise BearingInputError(f"load must be finite and at most {w_max:.4g} N (L D max(ps, pa) "
                                    f"(1 + Lambda): more than any film carries), got {Wl.tolist()} N")
        if not (math.isfinite(tol) and tol > 0):
            raise BearingInputError(f"equilibrium tolerance must be finite and > 0, got {tol}")
        volts = self.voltages_array(voltages)

        def fk(e):
            c = self.coefficients(e[0], e[1], omega, voltages=volts, whirl=0.0)
            return c.static.force, c.K, c.static

        e, s, it = solve_equilibrium(fk, Wl, self.h0, e0=e0, tol=tol)
        return Equilibrium(float(e[0]), float(e[1]), Wl, it, s, self.h0)

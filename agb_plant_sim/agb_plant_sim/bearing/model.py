"""``GasBearing``: the active gas bearing built from ``bearing.yaml``.

Public API (stable; SI units, X down, Y at theta = 90 deg, forces on the journal):

    gb = GasBearing.from_params(load("bearing", overrides))   # or GasBearing(overrides=[...])
    gb = GasBearing(BearingConfig.from_params(p))              # the typed config (bearing/config.py)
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

from agb_common.params import Params, load

from .config import INJECTORS, BearingConfig
from .equilibrium import solve_equilibrium
from .grid import Grid
from .injection import CdModel, Orifice, cell_weights
from .perturbation import actuator_sensitivity, impedance
from .reynolds import ContactError, FilmSolver, FilmState

__all__ = ["GasBearing", "StaticResult", "Equilibrium", "Coefficients", "INJECTORS", "rpm_to_rad",
           "BearingInputError", "ContactError", "BearingConfig"]


class BearingInputError(ValueError):
    """A numeric input of the bearing API is non-finite or outside its range."""


def _number(name: str, v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise BearingInputError(f"{name} must be a number, got {v!r}") from None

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
    state: FilmState | None = field(repr=False, default=None)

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

    def __init__(self, params: Params | BearingConfig | None = None, overrides=None):
        """``params``: the bearing file (default ``bearing.yaml`` with ``overrides``),
        read into a :class:`BearingConfig` here, or a :class:`BearingConfig` itself."""
        if isinstance(params, BearingConfig):
            if overrides:
                raise TypeError("GasBearing: overrides apply to a parameter file, not to a BearingConfig "
                                "(use dataclasses.replace)")
            self.params: Params | None = None
            config = params
        else:
            if params is None:
                params = load("bearing", overrides)
            elif overrides:
                params = params.with_overrides(overrides)
            self.params = params
            config = BearingConfig.from_params(params)
        self.config = c = config
        self.D = c.diameter
        self.R = self.D / 2
        self.L = c.length
        self.h0 = c.clearance
        self.mu = c.viscosity
        self.pa = c.ambient_pressure
        self.rt = c.gas_constant * c.temperature
        self.profile = c.profile
        self.r0 = c.orifice_diameter / 2
        self.ri = c.pin_diameter / 2
        self.l0 = c.feeding_length
        dis = c.discharge
        self.cd_model = CdModel(kind=dis.model, c0=dis.constant, u_closed=dis.closed_voltage,
                                eu_pressure_scaling=dis.eu_pressure_scaling,
                                eu_reference_pressure=dis.eu_reference_pressure,
                                eu_fit_max_voltage=dis.eu_fit_max_voltage, u_exponent=dis.voltage_exponent)
        self.eu_percent = dis.eu_in_percent
        self.cd_scale = dis.scale
        self.bias = c.bias_voltage
        self.S = np.zeros((4, 2))
        for col, pair in ((0, c.x_pair), (1, c.y_pair)):
            for name, sign in pair:
                self.S[INJECTORS.index(name), col] = sign
        self.weight_share = c.weight_share
        # injectors (the open ones)
        self.orifices = [Orifice(j.name, np.deg2rad(j.angle_deg), c.axial_position * self.L, self.r0, self.ri,
                                 self.profile) for j in c.injectors]
        self.open_idx = [j.index for j in c.injectors]
        self.ps_nominal = np.array([j.supply_pressure for j in c.injectors])
        self.ps_abs = self.ps_nominal + (self.pa if c.supply_pressure_reference == "gauge" else 0.0)
        # grid + solver
        g = c.grid
        self.grid = Grid.build(g.n_theta, g.n_z, self.L / self.R, [o.angle for o in self.orifices], self.r0 / self.R,
                               cluster_amp=g.cluster_amp, cluster_width=g.cluster_width, half=g.half)
        weights = [cell_weights(self.grid, self.R, o, g.subsamples) for o in self.orifices]
        W = np.array(weights) if weights else np.zeros((0, self.grid.n))
        self.solver = FilmSolver(self.grid, self.R, self.h0, self.mu, self.pa, self.rt, self.l0, W)
        self.tol = c.solver.tolerance
        self.maxit = c.solver.max_iterations
        self.max_lambda = c.solver.max_bearing_number
        self.max_omega = self.max_lambda * self.pa * self.h0 ** 2 / (6 * self.mu * self.R ** 2)
        self._last = None

    @classmethod
    def from_params(cls, params: Params) -> GasBearing:
        return cls(params)

    def with_overrides(self, overrides) -> GasBearing:
        if self.params is None:
            raise TypeError("GasBearing.with_overrides: built from a BearingConfig, not a parameter file "
                            "(use dataclasses.replace on .config)")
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

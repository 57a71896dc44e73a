"""The rig as simulated by ``plant_node`` with ``model: fe_linear``.

Finite-element rotor (``rotor/``, 72 DOF, z = [q, q̇], 144 states) on the
gas bearing linearised about its static equilibrium at each speed (K, D and
the per-injector actuator sensitivity from the MRE model, ``bearing/``,
synchronous whirl), plus the ball bearing. Its input is the four injectors'
effective voltages (the piezo valves, ``piezo_valve.py``, sit between the
controller's command and the film: in ``PlantSimulation`` or in the valve
node, see ``plant.py``). Gravity is balanced at equilibrium, so all signals are
deviations from the static equilibrium at the current speed.

Speed scheduling: the bearing table and the exact zero-order-hold
discretisation (Ad, Ed) are computed once on a speed grid; a step at speed Ω
blends the two bracketing grid models linearly, which is exact at the grid
speeds and second order in the grid spacing between them. Inputs are the
valve-induced film force on the journal (node 6) and the external force on
the disc (node 1: unbalance, hammer); outputs the disc (sensor) and journal
displacements.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from agb_common.discretize import zoh
from agb_common.params import Params, load
from agb_plant_sim.scheduled_step import ScheduledStep

if TYPE_CHECKING:
    from agb_plant_sim.bearing.table import CoefficientTable
    from agb_plant_sim.rotor.assembly import RotorModel

__all__ = ["FELinearPlant", "LinearisedRig", "linearised_rig"]


@dataclass
class LinearisedRig:
    """The rotor model and the MRE bearing tabulated over the speed grid, as
    ``plant.yaml``'s ``fe_linear`` section defines them (one place, shared by
    the plant and the controller design model)."""
    model: RotorModel
    rotor_params: Params
    bearing_params: Params
    speeds_rpm: np.ndarray
    weight_share: float        # [N] vertical load on the gas film
    table: CoefficientTable    # one pressure, bias, layout


_RIGS: dict[str, LinearisedRig] = {}
_OPERATORS: dict[str, tuple] = {}          # discretised operators per rig, dt and model (see _operators)


def _zoh_cache_path(As, E, dt: float, bearing_params: Params):
    """Disk-cache file of the ZOH operators of these exact continuous models (A per grid
    speed, E, dt; numpy/scipy versions), in the bearing tables' folder, or None when it
    cannot be created. A cached S is what the 25 expm gave for these inputs: bit-identical."""
    import hashlib

    import scipy

    from agb_plant_sim.bearing.table import cache_dir
    h = hashlib.sha256(f"fe-linear-zoh-1|{np.__version__}|{scipy.__version__}|{float(dt)!r}".encode())
    for a in (*As, E):
        a = np.ascontiguousarray(a, dtype=float)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    d = cache_dir(bearing_params)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d / f"fe_linear_zoh_{h.hexdigest()[:20]}.npz"


def _save_npz(path, **arrays) -> None:
    """Write an npz atomically (a temp file renamed); a read-only folder is skipped."""
    import os
    import tempfile
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass


def _rig_key(p: Params) -> str:
    from agb_plant_sim.calibration import calibration_digest
    return p.section("fe_linear").digest() + calibration_digest()


def linearised_rig(p: Params, progress=False) -> LinearisedRig:
    """The rig of ``p``'s ``fe_linear`` section, memoised in-process on its digest and the
    calibration's (the bearing table comes from its disk cache; nothing here is mutated)."""
    key = _rig_key(p)
    if key not in _RIGS:
        _RIGS[key] = _linearised_rig(p, progress)
    return _RIGS[key]


def _linearised_rig(p: Params, progress=False) -> LinearisedRig:
    from agb_plant_sim.bearing.table import coefficient_table
    from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load

    s = p.section("fe_linear")
    rp = load("rotor", s.strings("rotor_overrides"))
    bp = load("bearing", s.strings("bearing_overrides"))
    model = build_rig(rp)
    speeds = np.linspace(0.0, s.float("max_rpm", positive=True), s.int("speed_points", lo=2))
    w = gas_bearing_static_load(model)
    table = coefficient_table(bp, speeds_rpm=speeds, load=[w, 0.0], whirl_ratio=1.0, progress=progress)
    ok = table.ok[0, 0, 0]
    if not np.all(ok):
        raise ValueError(f"gas bearing has no equilibrium at {speeds[~ok]} rpm for these parameters")
    return LinearisedRig(model, rp, bp, speeds, w, table)


class FELinearPlant:
    """Speed-scheduled linear FE rotor–bearing model with valves, stepped at ``dt``."""

    def __init__(self, p: Params, dt: float, progress=False):
        rig = linearised_rig(p, progress)
        self.model, self.table, self.speeds_rpm = rig.model, rig.table, rig.speeds_rpm
        self._grid = [float(v) for v in self.speeds_rpm]
        self.weight_share = rig.weight_share
        self.bearing_params = rig.bearing_params
        self.bias = rig.bearing_params.float("actuation.bias_voltage")
        self.clearance = rig.bearing_params.float("bearing.clearance", positive=True)
        self.K = self.table.K[0, 0, 0]                 # (ns, 2, 2)
        self.D = self.table.D[0, 0, 0]
        self.B_inj = self.table.B_injector[0, 0, 0]    # (ns, 2, 4) N/V per injector
        self.eq = np.stack([self.table.eX[0, 0, 0], self.table.eY[0, 0, 0]], axis=1)
        self._eq_list = self.eq.tolist()

        m = self.model
        n = m.ndof
        g, d = m.meta["gas_bearing_node"], m.meta["sensor_node"]
        E = np.zeros((2 * n, 4))                       # inputs: [Fx, Fy] journal, [Fx, Fy] disc
        E[n:, 0:2] = m.Minv @ m.bearing_input("gas", g)   # film force: journal (+), housing (-) if supported
        E[n:, 2:4] = m.Minv[:, [4 * d, 4 * d + 1]]
        self.n = 2 * n
        self._rig_key = _rig_key(p) + f"|{dt!r}"
        self._discretise(E, dt)
        self.i_disc = [4 * d, 4 * d + 1]
        self.i_journal = [4 * g, 4 * g + 1]
        self.i_journal_vel = [n + 4 * g, n + 4 * g + 1]
        h = m.housing_dofs("gas")                      # film gap = journal - housing
        self.i_housing = [] if h is None else [h.start, h.start + 1]
        self.i_housing_vel = [] if h is None else [n + h.start, n + h.start + 1]
        self.dt = dt
        #: effective voltages of the last step [V] (a tuple after ``step4``)
        self.u_eff: np.ndarray | tuple[float, float, float, float] = np.full(4, self.bias)
        self.omega = 0.0
        self._i, self._w = 0, 0.0                     # speed bracket of self.omega

    def _operators(self, build):
        """``build()`` memoised in-process per rig, dt and model class (the exact ZOH of
        25 grid models is most of a plant's set-up; a run-up builds a plant per mode;
        fe_linear's also on disk, :func:`_zoh_cache_path`, for the next process)."""
        key = f"{type(self).__name__}|{self._rig_key}"
        if key not in _OPERATORS:
            ops = build()
            for a in ops:
                if isinstance(a, np.ndarray):
                    a.setflags(write=False)       # shared by every plant of this rig
            _OPERATORS[key] = ops
        return _OPERATORS[key]

    def _discretise(self, E: np.ndarray, dt: float) -> None:
        """Exact ZOH ``(Ad, Ed)`` of the 144-state model at every grid speed (inputs
        ``E``: journal and disc forces), stored as one operator ``S = [Ad, Ed]`` per
        grid speed on x = [z, f_journal, f_disc] (``scheduled_step``; ``Ad``, ``Ed`` are
        views of it). ``fe_reduced`` overrides this."""
        def build():
            As = self.state_matrices()
            path = _zoh_cache_path(As, E, dt, self.bearing_params)
            if path is not None and path.is_file():
                try:
                    with np.load(path) as f:
                        S = f["S"]
                    if S.shape == (len(As), self.n, self.n + E.shape[1]):
                        return (S,)
                except (OSError, ValueError, KeyError):
                    pass                                  # unreadable: recompute and rewrite
            S = np.empty((len(self.speeds_rpm), self.n, self.n + E.shape[1]))
            for i, A in enumerate(As):
                S[i, :, :self.n], S[i, :, self.n:] = zoh(A, E, dt)
            if path is not None:
                _save_npz(path, S=S)
            return (S,)
        (S,) = self._operators(build)
        self.Ad, self.Ed = S[:, :, :self.n], S[:, :, self.n:]
        self.core = ScheduledStep(S, self.B_inj, self.bias)

    @property
    def z(self) -> np.ndarray:
        """The 144-state (148 with the housing) vector [q, q̇] (a view, advanced in place)."""
        return self.core.x[:self.n]

    @z.setter
    def z(self, value) -> None:
        self.core.x[:self.n] = value

    @property
    def f_act(self) -> np.ndarray:
        """Film force of the valves on the journal over the last step [N]."""
        return self.core.f_act

    def state_matrices(self) -> list[np.ndarray]:
        """Continuous ``A`` (144 x 144) of the rotor on the linearised film at each grid speed."""
        from agb_plant_sim.rotor.rig import state_space
        return [state_space(self.model, rpm * math.pi / 30, self.K[i], self.D[i])[0]
                for i, rpm in enumerate(self.speeds_rpm)]

    # -- scheduling ----------------------------------------------------------
    def _bracket(self, omega: float) -> tuple[int, float]:
        sp = self._grid                               # the grid as floats (bisect: no numpy call per step)
        rpm = min(max(omega * 30 / math.pi, 0.0), sp[-1])
        i = min(bisect.bisect_right(sp, rpm) - 1, len(sp) - 2)
        w = (rpm - sp[i]) / (sp[i + 1] - sp[i])
        return i, w

    def _blend(self, table: np.ndarray) -> np.ndarray:
        """``table`` (per grid speed) at the current speed."""
        i, w = self._i, self._w
        return table[i] if w == 0.0 else (1 - w) * table[i] + w * table[i + 1]

    def _set_speed(self, omega: float) -> None:
        if omega != self.omega:
            self.omega = omega
            self._i, self._w = self._bracket(omega)

    def actuator_force(self, u_eff, omega: float) -> np.ndarray:
        """Film force on the journal [N] from the injectors' effective voltages
        ``u_eff`` [V] (bottom, top, left, right) about the bias (a copy; ``step``
        keeps the one it applied in ``f_act``)."""
        self._set_speed(omega)
        self.u_eff = u_eff
        return self.core.actuator_force(u_eff, self._i, self._w).copy()

    def step(self, u_eff, f_disc, omega: float) -> None:
        """Advance one sample: injector effective voltages ``u_eff`` [V], disc force
        ``f_disc`` [N], speed ``omega`` [rad/s]."""
        self._set_speed(omega)
        self.u_eff = u_eff
        self.core.step(u_eff, f_disc, self._i, self._w)

    def step4(self, a: float, b: float, c: float, d: float, fx: float, fy: float, omega: float) -> None:
        """:meth:`step` on floats: effective voltages (a, b, c, d) [V], disc force
        (fx, fy) [N] (the same result; ``u_eff`` keeps the voltages as a tuple)."""
        self._set_speed(omega)
        self.u_eff = (a, b, c, d)
        self.core.step4(a, b, c, d, fx, fy, self._i, self._w)

    # -- outputs ---------------------------------------------------------------
    def disc(self) -> np.ndarray:
        j = self.i_disc[0]
        return self.core.x[j:j + 2].copy()

    def journal(self) -> np.ndarray:
        """Journal displacement from the bearing centre [m]: equilibrium + deviation."""
        return np.array(self.journal_xy())

    def journal_xy(self) -> tuple[float, float]:
        """``journal()`` as two floats (the same operations: blended equilibrium + gap)."""
        ex, ey = self._eq_xy()
        x, a = self.core.x, self.i_journal[0]          # the index pairs are adjacent DOFs (x, y)
        if self.i_housing:
            gx, gy = (x[a:a + 2] - x[self.i_housing[0]:self.i_housing[0] + 2]).tolist()
        else:
            gx, gy = x[a:a + 2].tolist()
        return ex + gx, ey + gy

    def _eq_xy(self) -> tuple[float, float]:
        """The equilibrium blended at the current speed, as ``_blend(self.eq)`` on floats."""
        eq = self._eq_list
        i, w = self._i, self._w
        if w == 0.0:
            return eq[i][0], eq[i][1]
        v = 1 - w
        return v * eq[i][0] + w * eq[i + 1][0], v * eq[i][1] + w * eq[i + 1][1]

    def _gap(self, ij, ih) -> np.ndarray:
        x, a = self.core.x, ij[0]                     # the index pairs are adjacent DOFs (x, y)
        if ih:
            b = ih[0]
            return x[a:a + 2] - x[b:b + 2]
        return x[a:a + 2].copy()

    def film_force(self) -> np.ndarray:
        """Dynamic film force on the journal [N] (deviation from the weight share)."""
        q, qd = self._gap(self.i_journal, self.i_housing), self._gap(self.i_journal_vel, self.i_housing_vel)
        return -(self._blend(self.K) @ q + self._blend(self.D) @ qd) + self.f_act

"""The rig as simulated by ``plant_node`` with ``model: fe_linear``.

Finite-element rotor (``rotor/``, 72 DOF, z = [q, q̇], 144 states) on the
gas bearing linearised about its static equilibrium at each speed (K, D and
the per-injector actuator sensitivity from the MRE model, ``bearing/``,
synchronous whirl), plus the ball bearing; the four piezo valves
(``piezo_valve.py``: hysteresis and local PD loop) sit between the voltage
command and the film. Gravity is balanced at equilibrium, so all signals are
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

import math

import numpy as np
from scipy.linalg import expm

from agb_plant_sim.params import Params, load

__all__ = ["FELinearPlant"]


class FELinearPlant:
    """Speed-scheduled linear FE rotor–bearing model with valves, stepped at ``dt``."""

    def __init__(self, p: Params, dt: float, progress=False):
        from agb_plant_sim.bearing.table import coefficient_table
        from agb_plant_sim.piezo_valve import FourValves
        from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load, state_space

        s = p.section("fe_linear")
        self.model = build_rig(load("rotor", _strings(s, "rotor_overrides")))
        bparams = load("bearing", _strings(s, "bearing_overrides"))
        self.bias = bparams.float("actuation.bias_voltage")
        self.clearance = bparams.float("bearing.clearance", positive=True)
        top = s.float("max_rpm", positive=True)
        self.speeds_rpm = np.linspace(0.0, top, s.int("speed_points", lo=2))
        self.weight_share = gas_bearing_static_load(self.model)
        self.table = coefficient_table(bparams, speeds_rpm=self.speeds_rpm,
                                       load=[self.weight_share, 0.0], whirl_ratio=1.0,
                                       progress=progress)
        ok = self.table.ok[0, 0, 0]
        if not np.all(ok):
            bad = self.speeds_rpm[~ok]
            raise ValueError(f"gas bearing has no equilibrium at {bad} rpm for these parameters")
        self.K = self.table.K[0, 0, 0]                 # (ns, 2, 2)
        self.D = self.table.D[0, 0, 0]
        self.B_inj = self.table.B_injector[0, 0, 0]    # (ns, 2, 4) N/V per injector
        self.eq = np.stack([self.table.eX[0, 0, 0], self.table.eY[0, 0, 0]], axis=1)

        m = self.model
        n = m.ndof
        g, d = m.meta["gas_bearing_node"], m.meta["sensor_node"]
        E = np.zeros((2 * n, 4))                       # inputs: [Fx, Fy] journal, [Fx, Fy] disc
        E[n:, 0:2] = m.Minv[:, [4 * g, 4 * g + 1]]
        E[n:, 2:4] = m.Minv[:, [4 * d, 4 * d + 1]]
        self.n = 2 * n
        self.Ad = np.empty((len(self.speeds_rpm), 2 * n, 2 * n))
        self.Ed = np.empty((len(self.speeds_rpm), 2 * n, 4))
        big = np.zeros((2 * n + 4, 2 * n + 4))
        for i, rpm in enumerate(self.speeds_rpm):
            A, _, _ = state_space(m, rpm * math.pi / 30, self.K[i], self.D[i])
            big[:2 * n, :2 * n], big[:2 * n, 2 * n:] = A, E
            phi = expm(big * dt)
            self.Ad[i], self.Ed[i] = phi[:2 * n, :2 * n], phi[:2 * n, 2 * n:]
        self.i_disc = [4 * d, 4 * d + 1]
        self.i_journal = [4 * g, 4 * g + 1]
        self.valves = FourValves.from_params(load("valve", _strings(s, "valve_overrides"))) \
            if s.bool("valves") else None
        self.dt = dt
        self.z = np.zeros(2 * n)
        self.u_eff = np.full(4, self.bias)
        self.f_act = np.zeros(2)
        self.omega = 0.0

    # -- scheduling ----------------------------------------------------------
    def _bracket(self, omega: float) -> tuple[int, float]:
        rpm = min(max(omega * 30 / math.pi, 0.0), self.speeds_rpm[-1])
        i = min(int(np.searchsorted(self.speeds_rpm, rpm, side="right")) - 1, len(self.speeds_rpm) - 2)
        w = (rpm - self.speeds_rpm[i]) / (self.speeds_rpm[i + 1] - self.speeds_rpm[i])
        return i, w

    def actuator_force(self, u, omega: float) -> np.ndarray:
        """Film force on the journal [N] from the differential command u = (ux, uy) [V]."""
        if self.valves is not None:
            st = self.valves.step(float(u[0]), float(u[1]))
            self.u_eff = st.u_eff
        else:
            ux, uy = np.clip(u, -self.bias, 10.0 - self.bias)
            self.u_eff = self.bias + np.array([ux, -ux, uy, -uy])
        i, w = self._bracket(omega)
        B = (1 - w) * self.B_inj[i] + w * self.B_inj[i + 1]
        return B @ (self.u_eff - self.bias)

    def step(self, u, f_disc, omega: float) -> None:
        self.f_act = self.actuator_force(u, omega)
        f = np.concatenate([self.f_act, np.asarray(f_disc, float)])
        i, w = self._bracket(omega)
        z0 = self.z
        if w == 0.0:
            self.z = self.Ad[i] @ z0 + self.Ed[i] @ f
        else:
            self.z = (1 - w) * (self.Ad[i] @ z0 + self.Ed[i] @ f) + w * (self.Ad[i + 1] @ z0 + self.Ed[i + 1] @ f)
        self.omega = omega

    # -- outputs ---------------------------------------------------------------
    def disc(self) -> np.ndarray:
        return self.z[self.i_disc]

    def journal(self) -> np.ndarray:
        """Journal displacement from the bearing centre [m]: equilibrium + deviation."""
        i, w = self._bracket(self.omega)
        eq = (1 - w) * self.eq[i] + w * self.eq[i + 1]
        return eq + self.z[self.i_journal]

    def film_force(self) -> np.ndarray:
        """Dynamic film force on the journal [N] (deviation from the weight share)."""
        i, w = self._bracket(self.omega)
        K = (1 - w) * self.K[i] + w * self.K[i + 1]
        D = (1 - w) * self.D[i] + w * self.D[i + 1]
        n2 = self.n // 2
        q, qd = self.z[self.i_journal], self.z[[n2 + j for j in self.i_journal]]
        return -(K @ q + D @ qd) + self.f_act


def _strings(s: Params, key: str) -> list[str]:
    raw = s.get_any(key, [])
    if raw is None:
        return []
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        from agb_plant_sim.params import ParamError
        raise ParamError(s.source, s.prefix + key, f"expected a list of KEY=VALUE strings, got {raw!r}")
    return raw

"""The rig as simulated with ``model: fe_reduced``: the ``fe_linear`` model reduced.

The same rotor, film linearisation, speed grid, inputs (the injectors' effective
voltages, the disc force) and outputs as :class:`agb_plant_sim.fe_plant.FELinearPlant`
(whose set-up it reuses; the ``fe_linear`` section of ``plant.yaml``), but the
144-state model at each grid speed is replaced by its modal reduction
(:mod:`agb_plant_sim.modal_reduction`): the modes with ``|lambda| <=`` the cut-off
``fe_reduced.cutoff_hz`` of ``plant.yaml``, plus the static residual of the truncated
ones, in coordinates that follow the kept invariant subspace across speeds. A step
is one (r + 6) x (r + 4) product per bracketing grid speed (state and outputs
together) instead of 144 x 148 (r = 28 states at the default 5 kHz).

Outputs: disc displacement, journal gap (journal minus housing) and its velocity,
from the reduced state plus the residual on the input held over the last step; the
journal position and the dynamic film force are formed from them exactly as
``fe_linear`` forms them from its full state.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from agb_common.params import Params
from agb_plant_sim.fe_plant import FELinearPlant
from agb_plant_sim.modal_reduction import reduce_modal
from agb_plant_sim.scheduled_step import ScheduledStep

__all__ = ["FEReducedPlant"]


class FEReducedPlant(FELinearPlant):
    """Speed-scheduled modal reduction of the ``fe_linear`` plant, stepped at ``dt``."""

    def __init__(self, p: Params, dt: float, progress=False):
        self.cutoff_hz = p.float("fe_reduced.cutoff_hz", positive=True)
        super().__init__(p, dt, progress=progress)

    def _discretise(self, E: np.ndarray, dt: float) -> None:
        m, n = self.model, self.n // 2
        g, d = m.meta["gas_bearing_node"], m.meta["sensor_node"]
        C = np.zeros((6, self.n))                       # disc; journal gap; gap velocity
        C[0, 4 * d] = C[1, 4 * d + 1] = 1.0
        C[2, 4 * g] = C[3, 4 * g + 1] = 1.0
        C[4, n + 4 * g] = C[5, n + 4 * g + 1] = 1.0
        h = m.housing_dofs("gas")
        if h is not None:                               # gap = journal - housing
            C[2, h.start] = C[3, h.start + 1] = -1.0
            C[4, n + h.start] = C[5, n + h.start + 1] = -1.0
        def build():
            modal = reduce_modal(self.state_matrices(), E, C, self.speeds_rpm, self.cutoff_hz)
            Ad, Ed = modal.discrete(dt)                 # (ns, r, r), (ns, r, 4)
            Cr, Dr = modal.Cr, modal.D                  # (ns, 6, r), (ns, 6, 4)
            # one operator per grid speed on x = [zeta; f]: [zeta_next; y_next] = S x, with
            # y_next = Cr zeta_next + Dr f (the residual on the input held over the step)
            S = np.concatenate([np.concatenate([Ad, Ed], axis=2),
                                np.concatenate([Cr @ Ad, Cr @ Ed + Dr], axis=2)], axis=1)
            return modal, S
        self.modal, self.S = self._operators(build)
        self.r = self.modal.r
        self.core = ScheduledStep(self.S, self.B_inj, self.bias)   # x = [zeta, f_journal, f_disc]

    def step(self, u_eff, f_disc, omega: float) -> None:
        """Advance one sample: injector effective voltages ``u_eff`` [V], disc force
        ``f_disc`` [N], speed ``omega`` [rad/s] (as ``fe_linear``)."""
        self._set_speed(omega)
        self.u_eff = u_eff
        self.core.step(u_eff, f_disc, self._i, self._w)

    @property
    def y(self) -> np.ndarray:
        """Outputs of the last step: disc, journal gap, gap velocity (6,) (a view)."""
        return self.core.y[self.r:]

    @property
    def zr(self) -> np.ndarray:
        """The reduced state (r,)."""
        return self.core.x[:self.r]

    # -- outputs ---------------------------------------------------------------
    def _no_full_state(self):
        raise AttributeError("fe_reduced keeps no 144-state vector z: use disc(), journal(), "
                             "film_force() (or model: fe_linear)")

    #: the parent's full state; fe_reduced has only ``zr`` (its assignment at set-up is ignored)
    z = property(_no_full_state, lambda self, value: None)

    def disc(self) -> np.ndarray:
        return self.y[0:2].copy()

    def journal(self) -> np.ndarray:
        """Journal displacement from the bearing centre [m]: equilibrium + gap deviation."""
        return np.array(self.journal_xy())

    def journal_xy(self) -> tuple[float, float]:
        """``journal()`` as two floats."""
        ex, ey = self._eq_xy()
        gx, gy = self.y[2:4].tolist()
        return ex + gx, ey + gy

    def film_force(self) -> np.ndarray:
        """Dynamic film force on the journal [N] (deviation from the weight share)."""
        return -(self._blend(self.K) @ self.y[2:4] + self._blend(self.D) @ self.y[4:6]) + self.f_act


def reduction_error(p: Params, cutoffs_hz, freqs_hz=None, speed_index=None, progress=False) -> dict:
    """Error of the modal reduction against the full 144-state model (the ``fe_linear``
    set-up of ``p``), per cut-off: FRF over ``freqs_hz`` (default 0-1 kHz) from the
    journal force and from the disc force to the disc, the journal gap and its velocity,
    continuous and as stepped (ZOH at ``step.dt``), max over the grid speeds
    ``speed_index`` (default all), relative to each FRF's peak; and the 1X unbalance
    response of the disc at every grid speed, relative pointwise. Returns a dict."""
    from agb_common.discretize import zoh
    from agb_plant_sim.fe_plant import linearised_rig
    from agb_plant_sim.rotor.rig import state_space

    rig = linearised_rig(p, progress)
    m, n = rig.model, rig.model.ndof
    K, D = rig.table.K[0, 0, 0], rig.table.D[0, 0, 0]
    g, d = m.meta["gas_bearing_node"], m.meta["sensor_node"]
    E = np.zeros((2 * n, 4))
    E[n:, 0:2] = m.Minv @ m.bearing_input("gas", g)
    E[n:, 2:4] = m.Minv[:, [4 * d, 4 * d + 1]]
    C = np.zeros((6, 2 * n))
    C[0, 4 * d] = C[1, 4 * d + 1] = 1.0
    C[2, 4 * g] = C[3, 4 * g + 1] = 1.0
    C[4, n + 4 * g] = C[5, n + 4 * g + 1] = 1.0
    h = m.housing_dofs("gas")
    if h is not None:
        C[2, h.start] = C[3, h.start + 1] = C[4, n + h.start] = C[5, n + h.start + 1] = -1.0
    sp = rig.speeds_rpm
    As = np.array([state_space(m, r * np.pi / 30, K[i], D[i])[0] for i, r in enumerate(sp)])
    dt = p.float("step.dt", positive=True)
    f = np.linspace(0.0, 1000.0, 201) if freqs_hz is None else np.asarray(freqs_hz, float)
    idx = range(len(sp)) if speed_index is None else list(speed_index)
    eye = np.eye(2 * n)
    full_c, full_d = {}, {}
    for i in idx:
        full_c[i] = np.array([C @ np.linalg.solve(2j * np.pi * x * eye - As[i], E) for x in f])
        Ad, Ed = zoh(As[i], E, dt)
        full_d[i] = np.array([C @ np.linalg.solve(z * eye - Ad, Ed) for z in np.exp(2j * np.pi * f * dt)])
    # 1X unbalance at every grid speed: disc force me W^2 (1, -i) at w = W, disc response
    W = sp * np.pi / 30
    fu = np.array([0, 0, 1.0, -1j])
    unb_full = np.array([C[:2] @ np.linalg.solve(1j * w * eye - As[i], E @ fu) for i, w in enumerate(W)])
    groups = {"disc": slice(0, 2), "journal": slice(2, 4), "journal_velocity": slice(4, 6)}
    inputs = {"journal_force": slice(0, 2), "disc_force": slice(2, 4)}
    out: dict[str, Any] = {"freqs_hz": f, "speeds_rpm": sp, "dt": dt, "cutoffs": []}
    for fc in cutoffs_hz:
        mm = reduce_modal(As, E, C, sp, fc)
        row = {"cutoff_hz": float(fc), "states": mm.r, "full_states": 2 * n, "frf": {}, "frf_stepped": {}}
        for key, H, Hr in (("frf", full_c, lambda i: mm.frf(i, f)),
                           ("frf_stepped", full_d, lambda i: mm.dfrf(i, f, dt))):
            errs: dict[str, float] = {}
            for i in idx:
                Hi, Hri = H[i], Hr(i)
                for go, so in groups.items():
                    for gi, si in inputs.items():
                        e = np.abs(Hri[:, so, si] - Hi[:, so, si]).max() / np.abs(Hi[:, so, si]).max()
                        errs[f"{go}/{gi}"] = max(errs.get(f"{go}/{gi}", 0.0), float(e))
            row[key] = errs
        unb_red = np.array([mm.Cr[i][:2] @ np.linalg.solve(1j * w * np.eye(mm.r) - mm.Ar[i], mm.Br[i] @ fu)
                            + mm.D[i][:2] @ fu for i, w in enumerate(W)])
        amp_f = np.linalg.norm(unb_full, axis=1)
        amp_r = np.linalg.norm(unb_red, axis=1)
        ok = amp_f > 0
        row["unbalance_1x"] = float(np.max(np.abs(amp_r[ok] / amp_f[ok] - 1)))
        row["unbalance_1x_vector"] = float(np.max(np.linalg.norm(unb_red - unb_full, axis=1)[ok] / amp_f[ok]))
        row["no_residual_frf"] = float(max(
            np.abs(mm.frf(i, f, residual=False)[:, 0:2] - full_c[i][:, 0:2]).max() / np.abs(full_c[i][:, 0:2]).max()
            for i in idx))
        out["cutoffs"].append(row)
    return out

"""Exact sampled propagation of the FE rotor with a linear film part; the rest of the journal force as an input.

The rotor (shaft, rigid disc, gyroscopics, ball bearing; ``z = [q, q']``) plus
a LINEAR reference film at the journal, f_lin = -(K e + D e') (the static
solver's synchronous coefficients at the grid speed, as ``fe_plant.py``), is
linear, ``z' = A(Omega) z + E u``, and one sample of length h is integrated
exactly for inputs of known shape:

    z1 = Ad z0 + B0 [g0, f_disc, 1, c1] + B1 (g1 - g0)

* ``g = f_film + K e + D e'`` is the part of the film force not in A (the
  remainder of the nonlinear film over its linearisation); it varies linearly
  over the sample (first-order hold between the two ends). The split keeps the
  hold's error, (omega h)^2/12 = 0.23 % of a 133 Hz force at h = 0.2 ms, off the
  linear part: held whole, the film force lost enough stiffness to move the
  unbalance response near a critical speed by 2 %. (A quadratic hold through
  three samples removed that error but made the undamped flexible modes grow.)
* the disc force (unbalance, hammer) is held over the sample (zero-order
  hold, exactly as ``fe_plant.py`` takes it); gravity is a constant input;
* when the journal touches the sleeve (``ContactSubsamples``) the sample is
  cut into n_sub sub-samples, the contact force is held at its END value over
  each (backward hold, implicit), and the film force is first-order held over
  the whole sample on the rotor WITHOUT the linear film part; the journal
  response at the sub-sample instants is a sum of precomputed Markov
  parameters (impulse responses), so a sub-sample costs a few 4-vectors.

The matrices are computed (``discretize.polynomial_hold``) on a speed grid and
blended linearly in speed between grid points (exact at the grid speeds, as
``fe_plant.py``).

Flexibly supported gas bearing (``rotor/bearing_support.py``, the calibration
in force): the film and the contact act in the GAP between the journal and the
housing, ``e = q_journal - q_housing`` (and its rate), with the force +f on the
journal and its reaction -f on the housing's two DOFs (``model.bearing_input``),
as in ``fe_plant.py``. All journal quantities here (``gap``, ``H``, ``M``...) are
of that gap; for a rigid housing the gap is the journal's own displacement.
"""
from __future__ import annotations

import math

import numpy as np

from agb_common.discretize import polynomial_hold

from .rig import gravity_force, with_gas_bearing

__all__ = ["RotorPropagator", "StepMatrices"]


class StepMatrices:
    """Discretised rotor for one sample length at every grid speed. Arrays
    indexed [speed, ...]: ``Ad`` (n, n), ``Bj`` (n, 2) journal force held,
    ``Bd`` (n, 2) disc force held, ``bg`` (n,) gravity over the sample,
    ``B1`` (n, 2) journal force growing as s/h. ``K``, ``D`` (ns, 2, 2): the
    linear film part in A at each grid speed."""

    def __init__(self, model, speeds_rad, h, K, D):
        n = model.ndof
        gnode, dnode = model.meta["gas_bearing_node"], model.meta["sensor_node"]
        E = np.zeros((2 * n, 5))
        E[n:, 0:2] = model.Minv @ model.bearing_input("gas", gnode)   # journal +f, housing -f
        E[n:, 2:4] = model.Minv[:, [4 * dnode, 4 * dnode + 1]]
        E[n:, 4] = model.Minv @ gravity_force(model)
        ns = len(speeds_rad)
        self.h = float(h)
        self.Ad = np.empty((ns, 2 * n, 2 * n))
        self.Bj = np.empty((ns, 2 * n, 2))
        self.Bd = np.empty((ns, 2 * n, 2))
        self.bg = np.empty((ns, 2 * n))
        self.B1 = np.empty((ns, 2 * n, 2))
        self.K, self.D = np.asarray(K, float), np.asarray(D, float)
        for i, om in enumerate(speeds_rad):
            A = model.state_matrix(float(om), None, with_gas_bearing(model, self.K[i], self.D[i]))
            Ad, (B0, B1) = polynomial_hold(A, E, h, 1)
            self.Ad[i], self.Bj[i], self.Bd[i], self.bg[i] = Ad, B0[:, 0:2], B0[:, 2:4], B0[:, 4]
            self.B1[i] = B1[:, 0:2]

    def blended(self, i: int, w: float):
        """(Ad, Bj, Bd, bg, B1) at the speed between grid points i and i+1 (weight w)."""
        names = ("Ad", "Bj", "Bd", "bg", "B1")
        if w == 0.0:
            return tuple(getattr(self, k)[i] for k in names)
        return tuple((1.0 - w) * getattr(self, k)[i] + w * getattr(self, k)[i + 1] for k in names)


class ContactSubsamples:
    """The rotor without film over one sample cut into N sub-samples, at every
    grid speed. For journal states ev_j = [e, e'] at the sub-sample ends j = 1..N:

        ev_j = M_j z0 + F0_j f0 + F1_j f1 + Fd_j f_disc + fg_j + sum_{k<=j} H_{j-k} c_k

    (film force linear from f0 to f1 over the sample, disc force and gravity
    held, contact force c_k held over sub-sample k at its end value), and the
    end state z_N = Ad z0 + Q0 f0 + Q1 f1 + Qd f_disc + qg + sum_k R_{N-k} c_k."""

    def __init__(self, model, speeds_rad, dt, N, gap):
        n = model.ndof
        gnode, dnode = model.meta["gas_bearing_node"], model.meta["sensor_node"]
        E = np.zeros((2 * n, 5))
        E[n:, 0:2] = model.Minv @ model.bearing_input("gas", gnode)   # contact and film: journal +, housing -
        E[n:, 2:4] = model.Minv[:, [4 * dnode, 4 * dnode + 1]]
        E[n:, 4] = model.Minv @ gravity_force(model)
        bearings = with_gas_bearing(model, np.zeros((2, 2)), np.zeros((2, 2)))
        ns, m = len(speeds_rad), 2 * n
        self.N = N
        names = dict(M=(N, 4, m), F0=(N, 4, 2), F1=(N, 4, 2), Fd=(N, 4, 2), fg=(N, 4), H=(N, 4, 2),
                     Ad=(m, m), Q0=(m, 2), Q1=(m, 2), Qd=(m, 2), qg=(m,), R=(N, m, 2))
        for k, shp in names.items():
            setattr(self, k, np.empty((ns,) + shp))
        self._names = tuple(names)
        C = np.asarray(gap, float)                 # (4, m): film gap [e, e'] = journal - housing
        h = dt / N
        for i, om in enumerate(speeds_rad):
            A = model.state_matrix(float(om), None, bearings)
            Ah, (B0, B1) = polynomial_hold(A, E, h, 1)
            Ad, (C0, C1) = polynomial_hold(A, E, dt, 1)
            self.Ad[i], self.Q0[i], self.Q1[i] = Ad, C0[:, :2] - C1[:, :2], C1[:, :2]
            self.Qd[i], self.qg[i] = C0[:, 2:4], C0[:, 4]
            # journal rows propagated: Mj = C Ah^j; film ramp over the whole sample from
            # sub-sample FOH pieces; H_k = C Ah^k B0j, R_k = Ah^k B0j
            Mj = C.copy()
            X0 = np.zeros((m, 2))
            X1 = np.zeros((m, 2))
            Xd = np.zeros((m, 2))
            xg = np.zeros(m)
            Rk = B0[:, :2].copy()
            for j in range(N):
                s0, s1 = j / N, (j + 1) / N
                # film piece over sub-sample j: f = f0 + sigma (f1 - f0), sigma in [s0, s1]
                X0 = Ah @ X0 + B0[:, :2] * (1 - s0) - B1[:, :2] * (s1 - s0)
                X1 = Ah @ X1 + B0[:, :2] * s0 + B1[:, :2] * (s1 - s0)
                Xd = Ah @ Xd + B0[:, 2:4]
                xg = Ah @ xg + B0[:, 4]
                Mj = Mj @ Ah
                self.M[i, j] = Mj
                self.F0[i, j], self.F1[i, j], self.Fd[i, j], self.fg[i, j] = C @ X0, C @ X1, C @ Xd, C @ xg
                self.H[i, j] = C @ Rk
                self.R[i, j] = Rk
                Rk = Ah @ Rk

    def blended(self, i: int, w: float) -> dict:
        if w == 0.0:
            return {k: getattr(self, k)[i] for k in self._names}
        return {k: (1.0 - w) * getattr(self, k)[i] + w * getattr(self, k)[i + 1] for k in self._names}


class RotorPropagator:
    """The rig's rotor with the linear film part ``K``, ``D`` (ns, 2, 2) discretised
    at ``dt`` on ``speeds_rpm``, and its contact sub-samples (``n_sub`` per
    sample, without the film part). ``journal`` indexes [x, y, x', y'] of the
    gas-bearing node in z, ``housing`` those of its housing (None if rigid);
    ``gap`` (4, n) maps z to the film gap [e, e'] = journal - housing."""

    def __init__(self, model, speeds_rpm, dt: float, n_sub: int, K, D):
        self.model = model
        self.speeds_rpm = np.asarray(speeds_rpm, float)
        if len(self.speeds_rpm) < 2 or np.any(np.diff(self.speeds_rpm) <= 0):
            raise ValueError("speed grid must be increasing with at least two points")
        if n_sub < 1:
            raise ValueError("n_sub must be >= 1")
        om = self.speeds_rpm * math.pi / 30
        self.dt, self.n_sub = float(dt), int(n_sub)
        n = model.ndof
        g, d = model.meta["gas_bearing_node"], model.meta["sensor_node"]
        self.n = 2 * n
        self.journal = np.array([4 * g, 4 * g + 1, n + 4 * g, n + 4 * g + 1])
        hs = model.housing_dofs("gas")
        self.housing = None if hs is None else np.array([hs.start, hs.start + 1, n + hs.start, n + hs.start + 1])
        self.gap = np.zeros((4, self.n))
        self.gap[np.arange(4), self.journal] = 1.0
        if self.housing is not None:
            self.gap[np.arange(4), self.housing] = -1.0
        self.disc = np.array([4 * d, 4 * d + 1])
        self.full = StepMatrices(model, om, dt, K, D)
        self.contact = ContactSubsamples(model, om, dt, self.n_sub, self.gap)

    def gap_of(self, z) -> np.ndarray:
        """Film gap [e, e'] (4,) of state ``z``: journal minus housing (the journal if rigid)."""
        if self.housing is None:
            return z[self.journal]
        return z[self.journal] - z[self.housing]

    def film_part(self, i: int, w: float) -> np.ndarray:
        """L = [K, D] (2, 4) of the linear film part at the blended speed: f_lin = -L [e, e']."""
        K = (1 - w) * self.full.K[i] + w * self.full.K[min(i + 1, len(self.full.K) - 1)]
        D = (1 - w) * self.full.D[i] + w * self.full.D[min(i + 1, len(self.full.D) - 1)]
        return np.hstack([K, D])

    def bracket(self, omega: float) -> tuple[int, float]:
        """Grid interval and weight of speed ``omega`` [rad/s] (clamped to the grid)."""
        s = self.speeds_rpm
        rpm = min(max(omega * 30 / math.pi, s[0]), s[-1])
        i = min(int(np.searchsorted(s, rpm, side="right")) - 1, len(s) - 2)
        return i, (rpm - s[i]) / (s[i + 1] - s[i])

"""Transient modified Reynolds equation: the squeeze term on the static solver's finite volumes.

The MRE with the time derivative kept (thesis eq. 3.3, J1 eq. 7),

    div(p h^3/(12 mu) grad p - U p h / 2) + ... = d(p h)/dt - p Vinj ,

is the static residual of ``reynolds.FilmSolver`` (net scaled mass outflow of
each cell minus its injected mass; same grid, fluxes, orifice weights and
Cd(e, u) model, reused, not copied) plus the storage of each cell,

    R(P1) = r_static(P1, H1, Lambda, g(e1, u_eff)) + c * D_t(H P),     c = sigma/omega * A_cell  [s],

with ``sigma/omega = 12 mu R^2 / (Pa h0^2)`` (the squeeze number per rad/s of
``perturbation.py``) and D_t a backward difference (BDF, variable step; order
1 for the first step without history, then 2, then the configured order) of
the cell mass P H. BDF2 is L-stable, so the film's fast local relaxation modes
(cell time constants of about 1 us << Ts) are damped instead of ringing, and
second order, so the squeeze damping at a 125 Hz whirl is within (omega h)^2/3 =
0.8 % at h = 0.2 ms; the default third order (BDF3, variable step, see
``bdf_weights``) cuts that to 0.02 % in magnitude and 0.1 % in phase. BDF3 is
A(86 deg)-stable only, which suffices here: the eigenvalues of the frozen-journal
film operator lie within 22 degrees of the negative real axis (production and
coarse grids, 0-30 krpm, hybrid and self-acting; the largest BDF3 root at Ts is
0.78). Written on the cell mass (conservative form), the discrete
mass balance telescopes exactly: summed over the cells, R = edge outflow -
injected + d(film mass)/dt, so injected - outflow - d(mass)/dt equals the
summed Newton residual every step (``mass_balance``).

Linearising R about a steady state gives exactly Lund's perturbation operator
(J + i omega c H) of ``reynolds.FilmSolver.impedance``: the small-amplitude
limit of this film is the K + i omega D of the static solver at the whirl
frequency, and its steady state is the static solution.

Near touchdown the smooth-film MRE loses validity (mixed lubrication below
h/sigma ~ 3, Patir & Cheng 1978) and h -> 0 would make it singular: the film
sees the journal at ``e_f = e s(|e|)/|e|``, ``s`` the identity up to h0 -
``soft_gap`` and then an exponential approach (C1) to h0 - ``min_gap``, so the
film thickness never falls below ``min_gap`` while the contact model
(``contact.py``) carries the load at |e| = h0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from .reynolds import FilmState

__all__ = ["TransientFilm", "FilmStepper", "FilmEval", "FilmStepError", "bdf_weights"]


def bdf_weights(h: float, past_steps=()) -> np.ndarray:
    """Weights a_j [1/s] of the backward difference dm/dt(t1) ~ sum_j a_j m_j over
    the levels t1, t0 = t1 - h, t0 - past_steps[0], ... (newest first): the
    derivative at t1 of the Lagrange polynomial through them (variable-step
    BDF of order 1 + len(past_steps); constant steps give backward Euler,
    (3/2, -2, 1/2)/h and (11/6, -3, 3/2, -1/3)/h)."""
    t = np.concatenate([[0.0, -h], -h - np.cumsum(past_steps)]) if len(past_steps) else np.array([0.0, -h])
    n = len(t)
    a = np.empty(n)
    a[0] = np.sum(1.0 / (t[0] - t[1:]))
    for j in range(1, n):
        others = [k for k in range(n) if k != j]
        num = np.prod([t[0] - t[k] for k in others if k != 0])
        den = np.prod([t[j] - t[k] for k in others])
        a[j] = num / den
    return a


@dataclass
class FilmEval:
    """One evaluation of the transient residual at (P, e). ``R`` (n,) scaled
    residual; ``force`` (2,) film force on the journal [N]; ``e_film`` the
    journal position the film sees [m]; ``Hc`` cell film thickness / h0;
    ``g`` source coefficients; ``dg_de`` (n_orifices, 2) per metre of e_film;
    ``de_film`` (2, 2) d e_film / d e."""
    R: np.ndarray
    force: np.ndarray
    e_film: np.ndarray
    H: tuple
    Hc: np.ndarray
    g: np.ndarray
    dg_de: np.ndarray
    de_film: np.ndarray
    jac_vals: np.ndarray | None = None


class TransientFilm:
    """The transient film of a :class:`~agb_plant_sim.bearing.GasBearing` (its grid,
    operator, orifices and Cd model). Lengths in m, times in s, P = p / Pa."""

    def __init__(self, bearing, min_gap: float, soft_gap: float):
        self.gb = bearing
        self.sv = sv = bearing.solver
        h0 = bearing.h0
        if not 0.0 < min_gap < soft_gap < h0:
            raise ValueError(f"need 0 < min_gap < soft_gap < clearance, got {min_gap}, {soft_gap}, {h0}")
        self.h0, self.min_gap, self.soft_gap = h0, float(min_gap), float(soft_gap)
        self.sigma_per_omega = 12.0 * sv.mu * sv.R ** 2 / (sv.pa * h0 ** 2)     # [s]
        self.c = self.sigma_per_omega * sv.area                                  # storage per cell [s]
        self.ps = bearing.ps_abs / bearing.pa
        self.n = sv.n
        # film mass [kg] = mass_kg * sum(area H P); flows [kg/s] = mass_scale * scaled flux
        self.mass_kg = sv.mass_scale * self.sigma_per_omega
        # dF/dP (2, n): the force is linear in P
        self.dF_dP = -sv.force_scale * np.stack([sv.wfx, sv.wfy])

    # -------------------------------------------------------------- geometry
    def film_position(self, e) -> tuple[np.ndarray, np.ndarray]:
        """(e_film, d e_film / d e): the journal position the film sees (soft
        saturation at h0 - min_gap, see the module docstring)."""
        e = np.asarray(e, float)
        r = float(np.hypot(e[0], e[1]))
        r1 = self.h0 - self.soft_gap
        if r <= r1:
            return e.copy(), np.eye(2)
        rmax = self.h0 - self.min_gap
        w = rmax - r1
        x = np.exp(-(r - r1) / w)
        s = rmax - w * x
        n = e / r
        ef = n * s
        J = (s / r) * np.eye(2) + (x - s / r) * np.outer(n, n)
        return ef, J

    def source(self, e_film, u_eff) -> tuple[np.ndarray, np.ndarray]:
        """Source coefficients g (n_orifices,) and dg/de_film (n_orifices, 2) per
        metre for journal position ``e_film`` [m] and effective voltages ``u_eff``
        (4,) [V] in the order bottom, top, left, right."""
        cd, dx, dy, _ = self.gb._cd(float(e_film[0]), float(e_film[1]), np.asarray(u_eff, float))
        sc = self.sv.src_scale
        return sc * cd, sc * np.stack([dx, dy], axis=1) if len(cd) else np.zeros((0, 2))

    # ------------------------------------------------------------- residual
    def evaluate(self, P, e, u_eff, lam: float, storage: float, history, jac: bool = False) -> FilmEval:
        """Transient residual ``r_static + c (storage H P + history) / 1`` at pressure
        ``P`` (n,) and journal position ``e`` [m]: ``storage`` = a1 / h [1/s] and
        ``history`` (n,) = (a0 m0 + am1 m_-1) / h [1/s] with the cell masses m = H P
        of the previous levels (``bdf_weights``). ``jac``: also the values of
        dR/dP on the solver's sparsity pattern."""
        sv = self.sv
        ef, de = self.film_position(e)
        H = sv.film(ef[0], ef[1])
        g, dg = self.source(ef, u_eff)
        r, vals = sv.residual(P, H, lam, g, self.ps, jac=jac)
        Hc = H[3]
        R = r + self.c * (storage * Hc * P + history)
        if jac:
            vals = vals.copy()
            vals[-self.n:] += self.c * storage * Hc         # last block of the pattern: the diagonal
        F = self.dF_dP @ (P - 1.0)
        return FilmEval(R, F, ef, H, Hc, g, dg, de, vals)

    def d_residual_d_e(self, P, ev: FilmEval, lam: float, storage: float) -> np.ndarray:
        """dR/de (n, 2) at fixed P [per metre of journal displacement]: film
        thickness in the fluxes and in the storage term, Cd(e), and the soft
        saturation of the film position."""
        sv = self.sv
        none: Any = None                  # force and flows: not part of this partial state (not read below)
        st = FilmState(P, none, none, 0.0, 0, 0.0, ex=float(ev.e_film[0]), ey=float(ev.e_film[1]),
                       lam=lam, g=ev.g, ps=self.ps)
        rx, ry, phx, phy, _ = sv.d_residual_d_e(st)
        d = np.stack([rx, ry], axis=1) + self.c[:, None] * storage * np.stack([phx, phy], axis=1)
        if len(ev.g):
            d = d + sv.d_residual_d_g(st).T @ ev.dg_de
        return d @ ev.de_film

    def cell_mass(self, P, Hc) -> np.ndarray:
        """Scaled cell masses H P (n,), the state of the storage term."""
        return Hc * P

    # ----------------------------------------------------------- diagnostics
    def flows(self, P, ev: FilmEval, lam: float) -> tuple[np.ndarray, float]:
        """(injected mass flow per open orifice [kg/s], edge outflow [kg/s]) at P."""
        st = self.sv._state(P, ev.H, lam, ev.g, self.ps, 0, 0.0, None, None, ev.e_film[0], ev.e_film[1])
        return st.inj_flow, st.edge_flow

    def mass(self, P, Hc) -> float:
        """Gas mass in the film [kg] (both halves on a half-length grid)."""
        return float(self.mass_kg * np.dot(self.sv.area, Hc * P))


class FilmStepError(RuntimeError):
    """The transient film could not be advanced (the Newton iteration failed)."""


class FilmStepper:
    """Time stepping of a :class:`TransientFilm`: history, backward differences of
    order up to ``order``, pressure predictor, and the chord-Newton solve of one
    step coupled to the journal through ``endpoint``.

    ``endpoint(f1) -> (e1, S, diag)`` gives the journal position [m] at the end of
    the step for the film force ``f1`` [N] there and its derivative S = de1/df1
    (2, 2) [m/N] (S = 0 for a prescribed motion). The unknown is the pressure
    field P1; the Jacobian is dR/dP + (dR/de) S dF/dP, a rank-2 update of the
    sparse film Jacobian, applied with the Sherman-Morrison-Woodbury formula.
    The factorisation of dR/dP (and Z = (dR/dP)^-1 dR/de) is reused across
    iterations and steps and refreshed when an iteration reduces the residual
    by less than ``refresh_ratio``; S is exact in every iteration. Stop: max
    |R| < ``tol`` x the static solver's flux scale."""

    def __init__(self, film: TransientFilm, order: int, tol: float, maxit: int, refresh_ratio: float):
        if order not in (1, 2, 3):
            raise ValueError(f"backward difference order must be 1, 2 or 3, got {order}")
        self.film, self.order, self.tol, self.maxit, self.refresh_ratio = film, order, tol, maxit, refresh_ratio
        self.stats = dict(newton_iterations=0, factorisations=0)
        self.relax = 1.0          # tolerance factor (> 1 only for a last-resort retry of a failed step)
        # retry of a failed step: start from the last accepted pressure (not the extrapolation, which can
        # overshoot by an order of magnitude near touchdown) and refactorise every iteration (full Newton)
        self.conservative = False
        self._lu: Any = None              # scipy SuperLU of the chord Jacobian
        self._Z: Any = None
        self._lu_storage: Any = None
        self.m_hist: list[np.ndarray] = []
        self.P_hist: list[np.ndarray] = []
        self.h_hist: list[float] = []

    def reset(self, P, Hc) -> None:
        """Start from the film state P (n,) with cell film thickness Hc (no history)."""
        self.m_hist = [self.film.cell_mass(P, Hc)]
        self.P_hist = [np.asarray(P, float)]
        self.h_hist = []
        self.invalidate()

    def invalidate(self) -> None:
        """Drop the stored factorisation."""
        self._lu = self._Z = self._lu_storage = None

    def storage_terms(self, h: float):
        """(storage [1/s], history (n,) [1/s]) for a step h: the residual is
        r_static(P1) + c (storage H1 P1 + history)."""
        k = min(self.order, len(self.m_hist))
        a = bdf_weights(h, self.h_hist[:k - 1])
        return a[0], sum(a[j + 1] * self.m_hist[j] for j in range(k))

    def predict(self, h: float) -> np.ndarray:
        """P at the end of the step extrapolated through the last three levels (Lagrange)."""
        Ps = self.P_hist
        t = np.concatenate([[0.0], -np.cumsum(self.h_hist[:len(Ps) - 1])])
        pred = np.zeros_like(Ps[0])
        for j, Pj in enumerate(Ps):
            pred += np.prod([(h - t[k]) / (t[j] - t[k]) for k in range(len(Ps)) if k != j]) * Pj
        return np.maximum(pred, 0.5 * Ps[0])

    def start(self, h: float) -> np.ndarray:
        """Starting pressure of a step: the extrapolation, or the last accepted field on a retry."""
        return self.P_hist[0].copy() if self.conservative else self.predict(h)

    def solve(self, h: float, endpoint, lam: float, u_eff):
        """(P1, FilmEval, diag of the last endpoint call) of one step of length h at
        bearing number ``lam`` and effective voltages ``u_eff``. Does not commit."""
        film, sv = self.film, self.film.sv
        storage, hist = self.storage_terms(h)
        P = self.start(h)
        tol, rn, rn_prev, refreshed = None, np.inf, np.inf, 0
        dFdP = film.dF_dP
        maxit = self.maxit if self.relax == 1.0 else 2 * self.maxit
        for it in range(maxit + 1):
            e1, S, diag = endpoint(dFdP @ (P - 1.0))
            ev = film.evaluate(P, e1, u_eff, lam, storage, hist)
            rn = float(np.abs(ev.R).max())
            if not math.isfinite(rn):
                break
            if tol is None:      # the static solver's residual scale: injected + Couette flux
                tol = self.tol * self.relax * max(1.0, float(np.sum((ev.g * film.ps ** 2) @ sv.W)), abs(lam) * 2 * np.pi)
            if rn < tol:
                self.stats["newton_iterations"] += it
                self._storage, self._hist = storage, hist
                return P, ev, diag
            if it == maxit:
                break
            # refactorise when the chord iteration contracts slowly (at most 3 times a step: a fresh
            # Jacobian at the current iterate restores Newton's contraction after a large change of
            # journal position or valve voltages)
            if (self._lu is None or self._lu_storage != storage or self.conservative
                    or (refreshed < 3 and (rn > self.refresh_ratio * rn_prev or (it >= 6 and not refreshed)))):
                evj = film.evaluate(P, e1, u_eff, lam, storage, hist, jac=True)
                self._lu = spla.splu(sv._matrix(evj.jac_vals), permc_spec=sv.permc)
                self._Z = self._lu.solve(film.d_residual_d_e(P, evj, lam, storage))
                self._lu_storage = storage
                self.stats["factorisations"] += 1
                refreshed += 1
            x0 = self._lu.solve(ev.R)
            Y = self._Z @ S
            dP = -(x0 - Y @ np.linalg.solve(np.eye(2) + dFdP @ Y, dFdP @ x0))
            step = 1.0
            low = P + dP < 0.2 * P                    # never let a pressure fall by > 80 % in one update
            if np.any(low):
                step = float(np.min(-0.8 * P[low] / dP[low]))
            P = P + step * dP
            rn_prev = rn
        self.invalidate()
        raise FilmStepError(f"transient film did not converge (|R| = {rn:.3g}, tol {tol})")

    def commit(self, h: float, P, ev: FilmEval, lam: float) -> dict:
        """Accept the step solved last; returns its mass balance [kg/s]:
        injected, outflow, d(film mass)/dt and injected - outflow - d(mass)/dt."""
        film = self.film
        inj, out = film.flows(P, ev, lam)
        m1 = film.cell_mass(P, ev.Hc)
        dmdt = film.mass_kg * float(film.sv.area @ (self._storage * m1 + self._hist))
        self.P_hist = [P] + self.P_hist[:2]
        self.m_hist = [m1] + self.m_hist[:2]
        self.h_hist = [h] + self.h_hist[:1]
        inj_total = float(np.sum(inj))
        return dict(injected=inj_total, outflow=float(out), dmass_dt=dmdt, residual=inj_total - float(out) - dmdt)


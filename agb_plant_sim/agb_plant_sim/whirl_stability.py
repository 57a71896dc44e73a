"""Linear stability of the rig on its gas film: the self-excited whirl threshold
from Lund's perturbation coefficients.

At speed Omega the journal sits at the static solver's equilibrium under the
weight share; small motions about it see the film impedance K(w) + i w D(w) of
the perturbation solution (``bearing.perturbation``, thesis eq. 3.9) at the
WHIRL frequency w of the motion, not at Omega. A mode of the FE rotor with that
film (and the housing support, ball bearing, gyroscopics: ``rotor.rig``) is
found by the fixed point w = |Im lambda(w)| (as the Campbell solver does for
frequency-dependent bearings, ``rotor/campbell.py``), and the rig is stable
when every mode has Re lambda < 0. At Re lambda = 0 the real-frequency
coefficients are exact (the motion is a pure harmonic), so the threshold speed
found here is the one the transient film (``fe_nonlinear_plant``) must show in
its small-amplitude limit. The whirl frequency ratio is w / Omega of the mode
that crosses.

Units SI; speeds in rad/s unless named ``rpm``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WhirlMode", "least_stable_mode", "stability_threshold"]


@dataclass
class WhirlMode:
    """Least stable mode at one speed: eigenvalue ``lam`` [1/s], growth rate
    ``sigma`` = Re lam [1/s], whirl frequency ``whirl`` [rad/s], whirl frequency
    ratio ``wfr`` = whirl / Omega, the journal equilibrium ``e`` [m] and the
    film coefficients ``K`` [N/m], ``D`` [N s/m] at the whirl frequency."""
    omega: float
    lam: complex
    whirl: float
    e: tuple
    K: np.ndarray
    D: np.ndarray

    @property
    def sigma(self) -> float:
        return float(self.lam.real)

    @property
    def wfr(self) -> float:
        return self.whirl / self.omega if self.omega > 0 else math.nan


def _modes(model, omega, K, D, f_max):
    from agb_plant_sim.rotor.rig import with_gas_bearing
    lam = np.linalg.eigvals(model.state_matrix(omega, None, with_gas_bearing(model, K, D)))
    lam = lam[(lam.imag > 0) & (abs(lam) < 2 * math.pi * f_max)]
    return lam


def least_stable_mode(model, gb, omega: float, load, voltages=None, f_min: float = 10.0, f_max: float = 500.0,
                      n_scan: int = 16, iterations: int = 40, tol: float = 1e-7, e0=None) -> WhirlMode:
    """The least stable mode of ``model`` (rotor.rig RotorModel) on gas bearing
    ``gb`` (bearing.GasBearing) at spin ``omega`` [rad/s] under ``load`` (2,) [N]
    (the weight share along +X), among modes whirling between ``f_min`` and
    ``f_max`` [Hz]. The film's coefficients are evaluated on a geometric scan of
    ``n_scan`` whirl frequencies w_j; an eigenvalue with Im lambda within half a
    scan step of w_j seeds the fixed point w = Im lambda(w) (a mode overdamped
    at the synchronous coefficients can be oscillatory and unstable at its own
    frequency, so the synchronous eigenvalues alone do not seed every mode)."""
    q = gb.equilibrium(float(load[0]), float(load[1]), omega, voltages=voltages,
                       e0=(0.5 * gb.h0, 0.0) if e0 is None else e0)
    st = q.static

    def coeffs(w):
        c = gb.coefficients(q.eX, q.eY, omega, voltages=voltages, whirl=float(w), static=st)
        return c.K, c.D

    grid = 2 * math.pi * np.geomspace(f_min, f_max, n_scan)
    r = math.sqrt(grid[1] / grid[0])
    seeds: list[complex] = []
    for w in grid:
        K, D = coeffs(w)
        lam = _modes(model, omega, K, D, 2 * f_max)
        seeds += [l for l in lam if w / r <= l.imag < w * r
                  and not any(abs(l - x) < 0.05 * abs(l) for x in seeds)]
    found: list[WhirlMode] = []
    for lam in seeds:
        w = lam.imag
        for _ in range(iterations):
            K, D = coeffs(w)
            cand = _modes(model, omega, K, D, 2 * f_max)
            lam = cand[np.argmin(abs(cand - lam))]
            done = abs(lam.imag - w) <= tol * w
            w = lam.imag
            if done:
                break
        else:
            continue                                  # no fixed point from this seed
        if 2 * math.pi * f_min <= w <= 2 * math.pi * f_max and not any(abs(m.lam - lam) < 1e-4 * abs(lam) for m in found):
            K, D = coeffs(w)
            found.append(WhirlMode(float(omega), complex(lam), float(w), (q.eX, q.eY), K, D))
    if not found:
        raise ValueError(f"no mode between {f_min} and {f_max} Hz")
    return max(found, key=lambda m: m.sigma)


def stability_threshold(model, gb, load, lo_rpm: float, hi_rpm: float, voltages=None,
                        xtol_rpm: float = 1.0, **kw):
    """Speed [rpm] in [lo_rpm, hi_rpm] where the least stable mode's growth rate
    crosses zero (bisection; ``lo_rpm`` must be stable, ``hi_rpm`` unstable),
    with that mode: (rpm, WhirlMode). Returns (None, mode at hi_rpm) if the rig is
    stable up to ``hi_rpm``."""
    f = lambda rpm: least_stable_mode(model, gb, rpm * math.pi / 30, load, voltages, **kw)  # noqa: E731
    m_lo, m_hi = f(lo_rpm), f(hi_rpm)
    if m_hi.sigma < 0:
        return None, m_hi
    if m_lo.sigma >= 0:
        raise ValueError(f"unstable already at {lo_rpm} rpm (growth {m_lo.sigma:.3g} 1/s)")
    a, b, sa, sb = lo_rpm, hi_rpm, m_lo.sigma, m_hi.sigma
    m = m_hi
    while b - a > xtol_rpm:
        c = b - sb * (b - a) / (sb - sa)                    # regula falsi, kept inside by bisection
        c = min(max(c, a + 0.1 * (b - a)), b - 0.1 * (b - a))
        m = f(c)
        if m.sigma < 0:
            a, sa = c, m.sigma
        else:
            b, sb, m_hi = c, m.sigma, m
    rpm = a - sa * (b - a) / (sb - sa)
    return rpm, f(rpm)

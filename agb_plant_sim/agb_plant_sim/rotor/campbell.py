"""Campbell diagram and critical speeds.

At each spin speed the bearing coefficients are evaluated at that speed; with
frequency-independent coefficients the whirl frequency is the synchronous one
(``omega = Omega``, thesis §3.2), with frequency-dependent coefficients each mode is
iterated to its own whirl frequency (:func:`.modal.modal`).

Branches are the sorted damped frequencies (continuous in speed even where modes
cross); a critical speed is a speed where a branch crosses the 1X line
``f = Omega / 2 pi``: found by sign change of ``f_i(Omega) - Omega/2pi`` on the grid
and refined by Brent's method on the exact eigen-solution. At a 1X crossing the
whirl frequency equals the spin speed, so synchronous coefficients are exact there.

``method="reduced"`` (default) solves every speed on the fixed reduced basis of
:mod:`.reduced` (all speeds as one batch, each mode checked by its error bound; a
speed that fails the check is solved in full) and refines the critical speeds on
the reduced eigenvalues, the root itself checked again (a crossing whose root fails
the check is refined on the full model). ``method="full"`` solves the full model
everywhere. ``CampbellResult.fallbacks`` counts the speeds solved in full.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .assembly import RotorModel
from .modal import _result, modal
from .reduced import ReducedBasisError, ReducedRotor

__all__ = ["CampbellResult", "campbell", "critical_speeds"]

RPM = 2 * np.pi / 60
#: Brent tolerance on a critical speed [rpm]
XTOL_RPM = 1e-3


@dataclass
class CampbellResult:
    speeds_rpm: np.ndarray       # (ns,)
    freq_hz: np.ndarray          # (ns, nm)
    zeta: np.ndarray             # (ns, nm)
    whirl: np.ndarray            # (ns, nm) whirl ratio
    direction: np.ndarray        # (ns, nm) "F"/"B"
    critical: list[dict]         # [{"mode": i+1, "rpm": .., "freq_hz": .., "whirl": "F"}]
    method: str = "full"         # "reduced" or "full"
    fallbacks: int = 0           # speeds (and critical-speed refinements) solved in full

    def to_dict(self):
        return {"speeds_rpm": self.speeds_rpm, "freq_hz": self.freq_hz, "zeta": self.zeta,
                "direction": self.direction.tolist(), "critical_speeds": self.critical,
                "method": self.method, "fallbacks": self.fallbacks}


def _reduced_basis(model, n_modes, bearings):
    try:
        return ReducedRotor.of(model, n_modes, model.bearings if bearings is None else bearings)
    except ReducedBasisError:
        return None


def _branch(model, rpm, i, bearings, order=1, method="full"):
    r = modal(model, rpm * RPM, bearings=bearings, n_modes=i + 1, method=method)
    return r.freq_hz[i] - order * rpm / 60.0, r


def _reduced_branch_fn(rr, i, bearings, order):
    """``f_i(rpm) - order rpm / 60`` from the reduced eigenvalues alone (no check)."""
    w0 = 2 * np.pi * 1e-6

    def g(rpm):
        lam = rr.eigenvalues(rpm * RPM, None, bearings)
        im = np.sort(lam.imag[lam.imag > w0])
        return im[i] / (2 * np.pi) - order * rpm / 60.0
    return g


def critical_speeds(model: RotorModel, speeds_rpm, freq_hz, n_modes, bearings=None,
                    refine=True, order=1, method="full") -> list[dict]:
    """1X (or ``order``-X) crossings of each branch, refined with Brent."""
    return _critical_speeds(model, speeds_rpm, freq_hz, n_modes, bearings, refine, order,
                            method)[0]


def _critical_speeds(model, speeds_rpm, freq_hz, n_modes, bearings, refine, order, method):
    """(crossings, number of reduced refinements redone on the full model)."""
    # here, not at the top: scipy.optimize is ~0.2-0.4 s to import and every plant's rig
    # imports this package (issue 10: the main job's start-up)
    from scipy.optimize import brentq
    out = []
    g = freq_hz - order * speeds_rpm[:, None] / 60.0
    bl = model.bearings if bearings is None else bearings
    freq_dep = any(getattr(b, "frequency_dependent", False) for b in bl)
    rr = _reduced_basis(model, n_modes, bearings) if method == "reduced" and not freq_dep else None
    fallbacks = 0
    for i in range(n_modes):
        s = np.sign(g[:, i])
        for k in np.nonzero(s[:-1] * s[1:] < 0)[0]:
            a, b = speeds_rpm[k], speeds_rpm[k + 1]
            r = None
            if refine and rr is not None:
                rpm = brentq(_reduced_branch_fn(rr, i, bl, order), a, b, xtol=XTOL_RPM, rtol=1e-10)
                r = _checked(rr, rpm, i + 1, bl)
                if r is None:                      # the root fails the check: refine in full
                    fallbacks += 1
            if r is None:
                if refine:
                    rpm = brentq(lambda x: _branch(model, x, i, bearings, order, "full")[0], a, b,
                                 xtol=XTOL_RPM, rtol=1e-10)
                else:
                    ga, gb = g[k, i], g[k + 1, i]
                    rpm = a - ga * (b - a) / (gb - ga)
                _, r = _branch(model, rpm, i, bearings, order, method)
            out.append({"mode": i + 1, "rpm": float(rpm), "freq_hz": float(r.freq_hz[i]),
                        "whirl": r.direction[i], "zeta": float(r.zeta[i])})
    out.sort(key=lambda d: d["rpm"])
    return out, fallbacks


def _checked(rr, rpm, n, bearings):
    """Checked reduced modes at ``rpm`` as a ModalResult, or None if the check fails."""
    try:
        got = rr.modes(rpm * RPM, n, None, bearings)
    except ReducedBasisError:
        return None
    return None if got is None else _result(rpm * RPM, got[0], got[1], got[3], "reduced", got[2])


def campbell(model: RotorModel, speeds_rpm, n_modes: int = 8, bearings=None,
             refine: bool = True, method: str = "reduced") -> CampbellResult:
    """Campbell diagram over ``speeds_rpm`` (first ``n_modes`` damped modes)."""
    if method not in ("full", "reduced"):
        raise ValueError(f"method must be 'full' or 'reduced', not {method!r}")
    speeds_rpm = np.asarray(speeds_rpm, float)
    ns = speeds_rpm.size
    F = np.full((ns, n_modes), np.nan)
    Z = np.full((ns, n_modes), np.nan)
    W = np.full((ns, n_modes), np.nan)
    Dn = np.full((ns, n_modes), "", dtype=object)
    bl = model.bearings if bearings is None else bearings
    freq_dep = any(getattr(b, "frequency_dependent", False) for b in bl)
    batch: list[Any] = [None] * ns          # per speed: (lam, V, est, n_real) of the reduced solve, or None
    if method == "reduced" and not freq_dep:
        rr = _reduced_basis(model, n_modes, bearings)
        if rr is not None:
            try:
                batch = rr.modes_many(speeds_rpm * RPM, n_modes, None, bl)
            except ReducedBasisError:
                batch = [None] * ns
    fallbacks = 0
    for k, rpm in enumerate(speeds_rpm):
        if batch[k] is not None:
            lam, V, est, n_real = batch[k]
            r = _result(rpm * RPM, lam, V, n_real, "reduced", est)
        else:
            r = modal(model, rpm * RPM, bearings=bearings, n_modes=n_modes, method=method)
        fallbacks += method == "reduced" and r.method != "reduced"
        m = min(n_modes, len(r.freq_hz))
        F[k, :m] = r.freq_hz[:m]
        Z[k, :m] = r.zeta[:m]
        W[k, :m] = r.whirl[:m]
        Dn[k, :m] = r.direction[:m]
    crit, fb = _critical_speeds(model, speeds_rpm, F, n_modes, bearings, refine, 1, method)
    fallbacks += fb
    return CampbellResult(speeds_rpm, F, Z, W, Dn, crit, method, fallbacks)

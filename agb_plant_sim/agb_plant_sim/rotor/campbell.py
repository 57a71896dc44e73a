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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .assembly import RotorModel
from .modal import modal

__all__ = ["CampbellResult", "campbell", "critical_speeds"]

RPM = 2 * np.pi / 60


@dataclass
class CampbellResult:
    speeds_rpm: np.ndarray       # (ns,)
    freq_hz: np.ndarray          # (ns, nm)
    zeta: np.ndarray             # (ns, nm)
    whirl: np.ndarray            # (ns, nm) whirl ratio
    direction: np.ndarray        # (ns, nm) "F"/"B"
    critical: list[dict]         # [{"mode": i+1, "rpm": .., "freq_hz": .., "whirl": "F"}]

    def to_dict(self):
        return {"speeds_rpm": self.speeds_rpm, "freq_hz": self.freq_hz, "zeta": self.zeta,
                "direction": self.direction.tolist(), "critical_speeds": self.critical}


def _branch(model, rpm, i, bearings, order=1):
    r = modal(model, rpm * RPM, bearings=bearings, n_modes=i + 1)
    return r.freq_hz[i] - order * rpm / 60.0, r


def critical_speeds(model: RotorModel, speeds_rpm, freq_hz, n_modes, bearings=None,
                    refine=True, order=1) -> list[dict]:
    """1X (or ``order``-X) crossings of each branch, refined with Brent."""
    out = []
    g = freq_hz - order * speeds_rpm[:, None] / 60.0
    for i in range(n_modes):
        s = np.sign(g[:, i])
        for k in np.nonzero(s[:-1] * s[1:] < 0)[0]:
            a, b = speeds_rpm[k], speeds_rpm[k + 1]
            if refine:
                rpm = brentq(lambda x: _branch(model, x, i, bearings, order)[0], a, b,
                             xtol=1e-3, rtol=1e-10)
            else:
                ga, gb = g[k, i], g[k + 1, i]
                rpm = a - ga * (b - a) / (gb - ga)
            _, r = _branch(model, rpm, i, bearings, order)
            out.append({"mode": i + 1, "rpm": float(rpm), "freq_hz": float(r.freq_hz[i]),
                        "whirl": r.direction[i], "zeta": float(r.zeta[i])})
    out.sort(key=lambda d: d["rpm"])
    return out


def campbell(model: RotorModel, speeds_rpm, n_modes: int = 8, bearings=None,
             refine: bool = True) -> CampbellResult:
    """Campbell diagram over ``speeds_rpm`` (first ``n_modes`` damped modes)."""
    speeds_rpm = np.asarray(speeds_rpm, float)
    ns = speeds_rpm.size
    F = np.full((ns, n_modes), np.nan)
    Z = np.full((ns, n_modes), np.nan)
    W = np.full((ns, n_modes), np.nan)
    Dn = np.full((ns, n_modes), "", dtype=object)
    for k, rpm in enumerate(speeds_rpm):
        r = modal(model, rpm * RPM, bearings=bearings, n_modes=n_modes)
        m = min(n_modes, len(r.freq_hz))
        F[k, :m] = r.freq_hz[:m]
        Z[k, :m] = r.zeta[:m]
        W[k, :m] = r.whirl[:m]
        Dn[k, :m] = r.direction[:m]
    crit = critical_speeds(model, speeds_rpm, F, n_modes, bearings, refine)
    return CampbellResult(speeds_rpm, F, Z, W, Dn, crit)

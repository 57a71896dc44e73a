"""Root locus of the PID gains on the design model (J4 Fig. 4) and the
closed-loop eigenvalues of the discrete PID as implemented in ``pid.py``.

Continuous root locus (as J4 Fig. 4): the reduced design model (8 states,
:mod:`agb_controller.design_model`) with the decoupled PD law in the agb
convention e = r - y, r = 0:

    u = Kp e + Kd ė = -Kp y - Kd ẏ,   ẏ = Cr (Ar x + Br u)

(the reduced model has a small direct path Cr Br from u to ẏ, zero in the
full model; it is kept and the algebraic loop solved exactly:
u = -(I + Kd Cr Br)⁻¹ (Kp Cr + Kd Cr Ar) x). Kp ∈ [0, -4e6] V/m and
Kd ∈ [0, 250] V s/m, both channels equal (J4).

Discrete PID: the laws of :class:`agb_controller.pid.PIDController`
(filtered derivative, integral, no saturation) closed around the ZOH model,
states [x, I, D, e_prev]; eigenvalues mapped to s = ln(z)/Ts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from agb_common.results import ResultMapping
from agb_controller.design_model import DesignModel, modal_frequencies

__all__ = ["pd_matrix", "root_locus", "pid_discrete_matrix", "first_modes", "summary", "RootLocus", "ModeSummary"]


@dataclass(frozen=True, eq=False)
class RootLocus(ResultMapping):
    """Eigenvalue tracks [1/s] (rows: gain values, columns: the first pairs, Im > 0;
    NaN once a root has left the oscillating set) under the Kp sweep ``kp``
    [V/m] at ``kd_fixed`` [V s/m] and the Kd sweep ``kd`` [V s/m] at
    ``kp_fixed`` [V/m], and whether the loop is stable at each value."""
    kp: np.ndarray
    kd: np.ndarray
    kp_tracks: np.ndarray
    kd_tracks: np.ndarray
    kp_stable: np.ndarray
    kd_stable: np.ndarray
    kd_fixed: float
    kp_fixed: float


@dataclass(frozen=True, eq=False)
class ModeSummary(ResultMapping):
    """The first two oscillating pairs: ``eigenvalues`` [1/s], ``fn_hz`` [Hz], ``zeta`` [-]."""
    eigenvalues: np.ndarray
    fn_hz: np.ndarray
    zeta: np.ndarray


def _diag2(g) -> np.ndarray:
    g = np.asarray(g, float)
    return np.diag(np.broadcast_to(g, (2,)).astype(float))


def pd_matrix(Ar, Br, Cr, kp, kd) -> np.ndarray:
    """Continuous closed-loop matrix with u = -Kp y - Kd ẏ (module doc)."""
    Kp, Kd = _diag2(kp), _diag2(kd)
    M = np.eye(2) + Kd @ Cr @ Br
    Fb = -np.linalg.solve(M, Kp @ Cr + Kd @ Cr @ Ar)
    return Ar + Br @ Fb


def _upper(lam):
    lam = np.asarray(lam, complex)
    return lam[lam.imag > 1e-9]


def first_modes(lam, n: int = 2) -> np.ndarray:
    """The n oscillating eigenvalues (Im > 0) of smallest |λ|."""
    up = _upper(lam)
    return up[np.argsort(np.abs(up))][:n]


def root_locus(dm: DesignModel, kp_values=None, kd_values=None, kp_fixed=0.0, kd_fixed=0.0,
               n_modes: int = 2) -> RootLocus:
    """Tracks of the first ``n_modes`` eigenvalue pairs (Im > 0) under a Kp
    sweep (Kd = kd_fixed) and a Kd sweep (Kp = kp_fixed). Tracks follow each
    root continuously (nearest-neighbour assignment between steps); a root
    that becomes real (static divergence of a too-soft film) leaves the
    oscillating set and its track ends as NaN."""
    kp_values = np.linspace(0.0, -4e6, 81) if kp_values is None else np.asarray(kp_values, float)
    kd_values = np.linspace(0.0, 250.0, 51) if kd_values is None else np.asarray(kd_values, float)

    def sweep(pairs):
        tracks = np.full((len(pairs), n_modes), np.nan + 0j)
        prev = None
        stable = np.zeros(len(pairs), bool)
        for i, (kp, kd) in enumerate(pairs):
            lam = np.linalg.eigvals(pd_matrix(dm.Ar, dm.Br, dm.Cr, kp, kd))
            stable[i] = bool(np.all(lam.real < 0))
            up = _upper(lam)
            if prev is None:
                tracks[i] = first_modes(lam, n_modes)
            else:
                ok = np.isfinite(prev)
                cost = np.abs(prev[ok][:, None] - up[None, :])
                r, c = linear_sum_assignment(cost)
                idx = np.where(ok)[0]
                for a, b in zip(r, c):
                    # a jump larger than the root's own size: it has left the oscillating set
                    if cost[a, b] < 0.5 * abs(prev[idx[a]]) + 50.0:
                        tracks[i, idx[a]] = up[b]
            prev = tracks[i]
        return tracks, stable

    kp_tr, kp_st = sweep([(kp, kd_fixed) for kp in kp_values])
    kd_tr, kd_st = sweep([(kp_fixed, kd) for kd in kd_values])
    return RootLocus(kp=kp_values, kd=kd_values, kp_tracks=kp_tr, kd_tracks=kd_tr,
                     kp_stable=kp_st, kd_stable=kd_st, kd_fixed=kd_fixed, kp_fixed=kp_fixed)


def pid_discrete_matrix(F, G, C, kp, ki, kd, cutoff_hz: float, ts: float) -> np.ndarray:
    """Discrete closed loop of ``PIDController`` around (F, G, C), r = 0:

        e_k = -C x_k
        I_k = I_{k-1} + Ki Ts e_k
        D_k = (D_{k-1} + Kd ωf (e_k - e_{k-1})) / (1 + ωf Ts)
        u_k = Kp e_k + I_k + D_k,   x_{k+1} = F x_k + G u_k

    State h_k = [x_k, I_{k-1}, D_{k-1}, e_{k-1}]."""
    Kp, Ki, Kd = _diag2(kp), _diag2(ki), _diag2(kd)
    wf = 2 * math.pi * cutoff_hz
    a = 1.0 / (1 + wf * ts)
    n = F.shape[0]
    I2, Z = np.eye(2), np.zeros
    # e_k = -C x ; expressions in terms of h_k
    E = np.hstack([-C, Z((2, 6))])                              # e_k
    Inew = np.hstack([Z((2, n)), I2, Z((2, 4))]) + Ki * ts @ E  # I_k
    Dnew = a * (np.hstack([Z((2, n + 2)), I2, Z((2, 2))])
                + Kd * wf @ (E - np.hstack([Z((2, n + 4)), I2])))
    U = Kp @ E + Inew + Dnew
    X = np.hstack([F, Z((n, 6))]) + G @ U
    return np.vstack([X, Inew, Dnew, E])


def summary(lam_c) -> ModeSummary:
    """ωn [Hz] and ζ of the first two oscillating pairs of continuous eigenvalues."""
    fm = first_modes(lam_c, 2)
    wn, z = modal_frequencies(fm)
    return ModeSummary(eigenvalues=fm, fn_hz=wn / (2 * math.pi), zeta=z)

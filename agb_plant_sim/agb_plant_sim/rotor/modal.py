"""Damped complex modes of the rotor at one spin speed.

From the first-order form ``z' = A z`` (``z = [q, q']``), eigenvalues
``lambda = -zeta wn + i wd``. Reported per mode (thesis eqs. 3.11-3.12):

* ``freq_hz = Im(lambda) / 2 pi`` (damped natural frequency),
* ``zeta = -Re(lambda) / |lambda|``,
* ``log_dec = -2 pi Re(lambda) / Im(lambda)``,
* whirl direction from the translational mode shape: with node motion
  ``x = Re(X e^{iwt})``, ``y = Re(Y e^{iwt})`` the orbit is swept from +X to +Y
  (the spin direction, +Z) iff ``Im(X conj(Y)) > 0``. The whirl ratio
  ``r = sum 2 Im(X conj(Y)) / sum(|X|^2 + |Y|^2)`` over all nodes is +1 for a
  circular forward orbit, -1 for circular backward, 0 for a straight line;
  ``direction`` is ``"F"`` if r > 0 else ``"B"``.

Only modes with ``Im(lambda) > 0`` are kept (one of each conjugate pair);
overdamped real roots are counted in ``n_real``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .assembly import RotorModel

__all__ = ["ModalResult", "modal", "modal_from_state", "whirl_ratio", "undamped_frequencies"]


@dataclass
class ModalResult:
    Omega: float                 # rad/s
    eigenvalues: np.ndarray      # complex, sorted by Im
    freq_hz: np.ndarray
    zeta: np.ndarray
    log_dec: np.ndarray
    whirl: np.ndarray            # whirl ratio in [-1, 1]
    direction: list[str]         # "F"/"B"
    shapes: np.ndarray           # (ndof, nmodes) complex, normalised to max |translation| = 1
    n_real: int = 0

    @property
    def rpm(self) -> float:
        return self.Omega * 60 / (2 * np.pi)

    def table(self, n: int | None = None) -> list[dict]:
        n = len(self.freq_hz) if n is None else min(n, len(self.freq_hz))
        return [{"mode": i + 1, "freq_hz": float(self.freq_hz[i]), "zeta": float(self.zeta[i]),
                 "log_dec": float(self.log_dec[i]), "whirl": self.direction[i],
                 "whirl_ratio": float(self.whirl[i])} for i in range(n)]


def whirl_ratio(shapes: np.ndarray) -> np.ndarray:
    """Whirl ratio of each column of ``shapes`` (global DOF order, 4 per node)."""
    X = shapes[0::4]
    Y = shapes[1::4]
    num = 2 * np.sum(np.imag(X * np.conj(Y)), axis=0)
    den = np.sum(np.abs(X) ** 2 + np.abs(Y) ** 2, axis=0)
    return num / np.where(den > 0, den, 1.0)


def modal_from_state(A: np.ndarray, ndof: int, Omega: float = 0.0,
                     n_modes: int | None = None, min_freq_hz: float = 1e-6) -> ModalResult:
    """Modes of a state matrix ``A`` of ``z = [q, q']`` (``ndof`` = len(q))."""
    lam, V = sla.eig(A, check_finite=False, overwrite_a=False)
    keep = lam.imag > 2 * np.pi * min_freq_hz
    n_real = int(np.sum(np.abs(lam.imag) <= 2 * np.pi * min_freq_hz))
    lam, V = lam[keep], V[:ndof, keep]
    order = np.argsort(lam.imag)
    if n_modes is not None:
        order = order[:n_modes]
    lam, V = lam[order], V[:, order]
    # normalise each shape: largest translation = 1 (real, positive)
    tr = np.concatenate([np.arange(0, ndof, 4), np.arange(1, ndof, 4)])
    k = tr[np.argmax(np.abs(V[tr]), axis=0)]
    ref = V[k, np.arange(V.shape[1])]
    V = V / np.where(np.abs(ref) > 0, ref, 1.0)
    r = whirl_ratio(V)
    zeta = -lam.real / np.abs(lam)
    return ModalResult(Omega=float(Omega), eigenvalues=lam, freq_hz=lam.imag / (2 * np.pi),
                       zeta=zeta, log_dec=-2 * np.pi * lam.real / lam.imag, whirl=r,
                       direction=["F" if x > 0 else "B" for x in r], shapes=V, n_real=n_real)


def modal(model: RotorModel, Omega: float = 0.0, *, omega: float | None = None,
          bearings=None, n_modes: int | None = None, iterate: bool | None = None,
          tol: float = 1e-6, max_iter: int = 40) -> ModalResult:
    """Complex modes of ``model`` at spin ``Omega`` (rad/s).

    Bearing coefficients are taken at whirl ``omega`` (default synchronous,
    ``omega = Omega``). If a bearing is frequency dependent and ``iterate`` is not
    False, each of the first ``n_modes`` modes (default 8) is iterated to its own
    whirl frequency (``omega = Im lambda``), fixed-point on the eigenvalue closest
    to the previous one.
    """
    bl = model.bearings if bearings is None else bearings
    freq_dep = any(getattr(b, "frequency_dependent", False) for b in bl)
    if iterate is None:
        iterate = freq_dep and omega is None
    res = modal_from_state(model.state_matrix(Omega, omega, bl), model.ndof, Omega, n_modes)
    if not iterate:
        return res
    nm = min(n_modes or 8, len(res.eigenvalues))
    lam_out, shapes = [], []
    for i in range(nm):
        lam_i = res.eigenvalues[i]
        for _ in range(max_iter):
            r = modal_from_state(model.state_matrix(Omega, lam_i.imag, bl), model.ndof, Omega)
            j = int(np.argmin(np.abs(r.eigenvalues - lam_i)))
            new = r.eigenvalues[j]
            done = abs(new - lam_i) <= tol * abs(lam_i)
            lam_i, shape = new, r.shapes[:, j]
            if done:
                break
        lam_out.append(lam_i)
        shapes.append(shape)
    lam = np.array(lam_out)
    V = np.array(shapes).T
    order = np.argsort(lam.imag)
    lam, V = lam[order], V[:, order]
    wr = whirl_ratio(V)
    return ModalResult(Omega=float(Omega), eigenvalues=lam, freq_hz=lam.imag / (2 * np.pi),
                       zeta=-lam.real / np.abs(lam), log_dec=-2 * np.pi * lam.real / lam.imag,
                       whirl=wr, direction=["F" if x > 0 else "B" for x in wr], shapes=V,
                       n_real=res.n_real)


def undamped_frequencies(model: RotorModel, fixed_dofs=(), *, include_bearings: bool = False,
                         Omega: float = 0.0, n: int | None = None, rigid_tol_hz: float = 1e-2):
    """Non-rotating undamped natural frequencies (Hz) of ``K_s (+ K_b) q = w^2 M q`` with
    the DOFs in ``fixed_dofs`` removed (e.g. pinned supports), via the symmetric
    generalised eigenproblem. Rigid-body zeros (< ``rigid_tol_hz``) are dropped.
    Each frequency of an axisymmetric rotor appears twice (x and y planes)."""
    K = model.K_shaft.copy()
    if include_bearings:
        Kb, _ = model.bearing_matrices(Omega)
        K = K + 0.5 * (Kb + Kb.T)
    free = np.setdiff1d(np.arange(model.ndof), np.asarray(fixed_dofs, int))
    w2 = sla.eigh(K[np.ix_(free, free)], model.M[np.ix_(free, free)], eigvals_only=True)
    f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    f = f[f > rigid_tol_hz]
    return f if n is None else f[:n]

"""Static equilibrium of the journal under a given load (Newton-Raphson, J1).

Solves F(eX, eY) + W = 0 for the journal displacement, with F the film force
on the journal and W the external load (gravity share along +X). The
Jacobian dF/de = -K(omega = 0) comes exact from the perturbation solve
(perturbation.py), so the iteration converges quadratically; steps are
limited to a quarter clearance and kept inside 0.95 h0, with backtracking on
the force imbalance.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["solve_equilibrium", "EquilibriumError"]


class EquilibriumError(RuntimeError):
    """No equilibrium found (load exceeds capacity, or no stiffness)."""


def solve_equilibrium(eval_fk: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, Any]], load: ArrayLike,
                      h0: float, e0: ArrayLike = (0.0, 0.0), tol: float = 1e-7, maxit: int = 40,
                      emax: float = 0.95) -> tuple[np.ndarray, Any, int]:
    """Journal position where the film force balances the load (damped Newton).

    Parameters
    ----------
    eval_fk : callable
        ``eval_fk(e) -> (F, K, state)``: film force F (2,) [N], stiffness
        K = -dF/de (2, 2) [N/m] and the solver state at journal position e [m].
    load : array_like, shape (2,)
        Static load W on the journal (X, Y) [N].
    h0 : float
        Radial clearance [m]; Newton steps are capped at h0/4.
    e0 : array_like, shape (2,)
        Starting position [m].
    tol : float
        Force imbalance tolerance relative to max(|W|, 1 N) [-].
    maxit : int
        Newton iterations.
    emax : float
        Largest eccentricity tried, as a fraction of h0 [-].

    Returns
    -------
    e : ndarray, shape (2,)
        Equilibrium position [m].
    state : object
        The solver state there.
    iterations : int
        Newton iterations used.

    Raises
    ------
    EquilibriumError
        Singular stiffness, a failed line search, or no convergence.
    """
    W = np.asarray(load, float)
    e = np.asarray(e0, float).copy()
    F, K, st = eval_fk(e)
    G = F + W
    ref = max(np.linalg.norm(W), 1.0)
    for it in range(1, maxit + 1):
        if np.linalg.norm(G) < tol * ref:
            return e, st, it - 1
        try:
            de = np.linalg.solve(K, G)
        except np.linalg.LinAlgError:
            raise EquilibriumError("singular film stiffness (no load capacity at this operating point)") from None
        n = np.linalg.norm(de)
        if n > 0.25 * h0:
            de *= 0.25 * h0 / n
        step = 1.0
        for _ in range(20):
            en = e + step * de
            if np.linalg.norm(en) > emax * h0:
                en = en * (emax * h0 / np.linalg.norm(en))
            try:
                Fn, Kn, stn = eval_fk(en)
            except ValueError:      # touched the sleeve
                step *= 0.5
                continue
            Gn = Fn + W
            if np.linalg.norm(Gn) < np.linalg.norm(G) or np.linalg.norm(Gn) < tol * ref:
                break
            step *= 0.5
        else:
            raise EquilibriumError(f"equilibrium line search failed at e = {e} m (|F + W| = {np.linalg.norm(G):.3g} N)")
        e, F, K, st, G = en, Fn, Kn, stn, Gn
    if np.linalg.norm(G) < 1e3 * tol * ref:
        return e, st, maxit
    raise EquilibriumError(f"equilibrium did not converge (|F + W| = {np.linalg.norm(G):.3g} N)")

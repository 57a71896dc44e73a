"""Exact zero-order-hold discretisation, shared by every sampled model of agb."""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm

__all__ = ["zoh"]


def zoh(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of ż = A z + B u with u held over each sample of ``dt``:
    the blocks of expm([[A, B], [0, 0]] dt)."""
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    n, m = A.shape[0], B.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    phi = expm(big * dt)
    return phi[:n, :n], phi[:n, n:]

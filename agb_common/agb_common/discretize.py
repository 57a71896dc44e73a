"""Exact zero-order and polynomial-hold discretisations, shared by the sampled models of agb."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

__all__ = ["zoh", "polynomial_hold"]


def zoh(A: ArrayLike, B: ArrayLike, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ż = A z + B u (u held over each sample).

    The blocks of expm([[A, B], [0, 0]] dt).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix [1/s].
    B : array_like, shape (n, m)
        Input matrix [state unit / (input unit s)].
    dt : float
        Sample time [s].

    Returns
    -------
    Ad : ndarray, shape (n, n)
        State transition over one sample [-].
    Bd : ndarray, shape (n, m)
        Input matrix of the sampled model [state unit / input unit].
    """
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    n, m = A.shape[0], B.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    phi = expm(big * dt)
    return phi[:n, :n], phi[:n, n:]



def polynomial_hold(A: ArrayLike, B: ArrayLike, dt: float, order: int = 2) -> tuple[np.ndarray, list[np.ndarray]]:
    """Discretisation of ż = A z + B u with u a polynomial over each sample.

    With u(s) = sum_k c_k (s/dt)^k over a sample, z1 = Ad z0 + sum_k B_k c_k,
    where B_k = int_0^dt e^{A (dt - s)} B (s/dt)^k ds (B0 is the zero-order
    hold, B0 + B1 (u1 - u0) the first-order hold). From one matrix exponential
    of the system augmented with the chain of integrators that generates the
    polynomial (Van Loan 1978, IEEE TAC 23:395; the FOH case in Franklin,
    Powell & Workman, Digital Control, §6.3).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix [1/s].
    B : array_like, shape (n, m)
        Input matrix [state unit / (input unit s)].
    dt : float
        Sample time [s].
    order : int
        Degree of the polynomial.

    Returns
    -------
    Ad : ndarray, shape (n, n)
        State transition over one sample [-].
    Bs : list of ndarray, shape (n, m) each
        B_0 ... B_order [state unit / input unit].
    """
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    n, m = A.shape[0], B.shape[1]
    N = n + (order + 1) * m
    big = np.zeros((N, N))
    big[:n, :n], big[:n, n:n + m] = A * dt, B * dt
    for k in range(order):               # y_k' = y_{k+1}: y_0(sigma) = sum_k y_k(0) sigma^k / k!
        big[n + k * m:n + (k + 1) * m, n + (k + 1) * m:n + (k + 2) * m] = np.eye(m)
    phi = expm(big)
    out: list[np.ndarray] = []
    fact = 1.0
    for k in range(order + 1):
        fact *= max(k, 1)
        out.append(phi[:n, n + k * m:n + (k + 1) * m] * fact)
    return phi[:n, :n], out

"""Steady unbalance (1X forced) response.

An unbalance ``m e`` (kg m) at node ``n`` with angular position ``phase`` (rad,
from +X toward +Y at t = 0) rotating at ``Omega`` about +Z exerts
``f_x = m e Omega^2 cos(Omega t + phase)``, ``f_y = m e Omega^2 sin(Omega t + phase)``,
i.e. complex amplitudes ``F_x = m e Omega^2 e^{i phase}``, ``F_y = -i F_x``
(``f = Re(F e^{i Omega t})``). The response ``q = Re(Q e^{i Omega t})`` solves

    (K + K_b - Omega^2 M + i Omega (D_b + Omega G)) Q = F

with the bearing coefficients at spin ``Omega`` and synchronous whirl.
Reported at the output node: amplitude and phase (lag positive, degrees) of x
and y, and the semi-major axis of the orbit ellipse.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from agb_common.results import ResultMapping

from .assembly import RotorModel

__all__ = ["unbalance_response", "UnbalanceResponse"]


@dataclass(frozen=True, eq=False)
class UnbalanceResponse(ResultMapping):
    """Steady 1X response at the output node, per speed (arrays of the speeds' length).

    Also a read-only mapping over these fields (``res["amp_x"]``), as the dict it replaces.

    Attributes
    ----------
    speeds_rpm : ndarray
        Spin speeds [rpm].
    x, y : ndarray of complex
        Complex amplitudes X, Y of x = Re(X e^{i Omega t}) [m].
    amp_x, amp_y : ndarray
        |X|, |Y| [m].
    phase_x_deg, phase_y_deg : ndarray
        Phase lags of x and y behind the unbalance force [deg].
    major_axis, minor_axis : ndarray
        Semi-axes of the orbit ellipse [m].
    forward_radius, backward_radius : ndarray
        Radii of the forward and backward circular components [m].
    """

    speeds_rpm: np.ndarray
    x: np.ndarray
    y: np.ndarray
    amp_x: np.ndarray
    amp_y: np.ndarray
    phase_x_deg: np.ndarray
    phase_y_deg: np.ndarray
    major_axis: np.ndarray
    minor_axis: np.ndarray
    forward_radius: np.ndarray
    backward_radius: np.ndarray

RPM = 2 * np.pi / 60


def unbalance_response(model: RotorModel, speeds_rpm: ArrayLike, unbalance_kgm: float, node_in: int,
                       node_out: int, phase: float = 0.0, bearings: Any = None) -> UnbalanceResponse:
    """Steady response to a rotating unbalance (module docstring: sign conventions).

    Parameters
    ----------
    model : RotorModel
        The rotor finite-element model.
    speeds_rpm : array_like
        Spin speeds [rpm].
    unbalance_kgm : float
        Unbalance m e [kg m].
    node_in : int
        Node carrying the unbalance (from 0).
    node_out : int
        Node whose response is reported (from 0).
    phase : float
        Angular position of the unbalance at t = 0, from +X toward +Y [rad].
    bearings : optional
        Bearing elements, as ``RotorModel.matrices`` takes them (default: the model's).

    Returns
    -------
    UnbalanceResponse
        Amplitudes [m], phase lags [deg] and orbit semi-axes [m] per speed.
    """
    speeds_rpm = np.asarray(speeds_rpm, float)
    X = np.zeros(speeds_rpm.size, complex)
    Y = np.zeros(speeds_rpm.size, complex)
    n = model.ndof
    F = np.zeros(n, complex)
    ix, iy = 4 * node_in, 4 * node_in + 1
    ox, oy = 4 * node_out, 4 * node_out + 1
    for k, rpm in enumerate(speeds_rpm):
        W = rpm * RPM
        M, K, C = model.matrices(W, None, bearings)
        F[:] = 0
        F[ix] = unbalance_kgm * W ** 2 * np.exp(1j * phase)
        F[iy] = -1j * F[ix]
        Q = np.linalg.solve(K - W ** 2 * M + 1j * W * C, F)
        X[k], Y[k] = Q[ox], Q[oy]
    # orbit semi-axes: forward/backward circular components
    # x + i y = (X + iY)/2 e^{iwt} + conj(X - iY)/2 e^{-iwt}
    fwd = np.abs(X + 1j * Y) / 2
    bwd = np.abs(X - 1j * Y) / 2
    return UnbalanceResponse(speeds_rpm=speeds_rpm, x=X, y=Y,
                             amp_x=np.abs(X), amp_y=np.abs(Y),
                             phase_x_deg=-np.degrees(np.angle(X)), phase_y_deg=-np.degrees(np.angle(Y)),
                             major_axis=fwd + bwd, minor_axis=np.abs(fwd - bwd),
                             forward_radius=fwd, backward_radius=bwd)

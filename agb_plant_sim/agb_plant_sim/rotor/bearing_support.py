"""Flexible support of a bearing housing: a rigid housing mass on springs and
dampers to ground, in series with the bearing's film.

The gas bearing's housing (aluminium housing, bronze sleeve, four injector
systems: thesis §2.1.2.2, Fig. 2.4) stands on two adjustable aluminium mounts
and a sub-plate. With a rigid support the film acts between the journal and
ground; with this element it acts between the journal and the housing, which
moves on its own 2 DOFs (X, Y)::

    m_h x_h'' + c x_h' + k x_h = -F_film        (F_film: the film force on the journal)
    F_film    = -K_f (x_j - x_h) - D_f (x_j' - x_h') + B* u

so the valve force acts between journal and housing, too. Units SI: mass kg,
stiffness N/m, damping N s/m, per direction (X vertical, Y horizontal).

Closed forms this module is checked against (tests/agb_plant_sim/test_bearing_support.py):
static series stiffness ``k_f k / (k_f + k)``; the frequency-domain
condensation ``Z_eq = Z_f - Z_f (Z_f + Z_s)^-1 Z_f`` with
``Z_s = k + i w c - w^2 m_h`` (:func:`condensed_impedance`), which the FE model
with the housing DOFs must reproduce at every frequency.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["BearingSupport", "condensed_impedance", "support_impedance"]


@dataclass
class BearingSupport:
    """Housing of bearing ``bearing`` (its ``name``, e.g. ``"gas"``): mass [kg],
    stiffness ``k`` = (kX, kY) [N/m] and damping ``c`` = (cX, cY) [N s/m] to ground."""
    bearing: str
    mass: float
    k: tuple[float, ...]
    c: tuple[float, ...] = (0.0, 0.0)

    def __post_init__(self) -> None:
        self.k = tuple(float(v) for v in np.broadcast_to(np.asarray(self.k, float), (2,)))
        self.c = tuple(float(v) for v in np.broadcast_to(np.asarray(self.c, float), (2,)))
        if not self.mass > 0 or min(self.k) <= 0 or min(self.c) < 0:
            raise ValueError(f"bearing support: need mass > 0, k > 0, c >= 0 (got {self.mass}, {self.k}, {self.c})")

    @property
    def K(self) -> np.ndarray:
        """Stiffness matrix diag(kX, kY) [N/m]."""
        return np.diag(self.k)

    @property
    def C(self) -> np.ndarray:
        """Damping matrix diag(cX, cY) [N s/m]."""
        return np.diag(self.c)


def support_impedance(s: BearingSupport, w: float) -> np.ndarray:
    """Dynamic stiffness of the housing on its support, K + i w C - w² m I.

    Parameters
    ----------
    s : BearingSupport
        The housing and its support.
    w : float
        Frequency [rad/s].

    Returns
    -------
    ndarray of complex, shape (2, 2)
        Dynamic stiffness [N/m].
    """
    return s.K + 1j * w * s.C - w ** 2 * s.mass * np.eye(2)


def condensed_impedance(Kf: ArrayLike, Df: ArrayLike, s: BearingSupport, w: float,
                        Bf: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Film in series with the housing support, as seen by the journal.

    Parameters
    ----------
    Kf : array_like, shape (2, 2)
        Film stiffness [N/m].
    Df : array_like, shape (2, 2)
        Film damping [N s/m].
    s : BearingSupport
        The housing and its support.
    w : float
        Frequency [rad/s].
    Bf : array_like, shape (2, n), optional
        Film force per valve volt [N/V].

    Returns
    -------
    Z_eq : ndarray of complex, shape (2, 2)
        Equivalent dynamic stiffness [N/m]: K_eq = Re Z_eq, D_eq = Im Z_eq / w.
    B_eq : ndarray, shape (2, n), or None
        Valve sensitivity (Z_f + Z_s)^-1 Z_s B_f [N/V] (None if ``Bf`` is None).
    """
    Zf = np.asarray(Kf, float) + 1j * w * np.asarray(Df, float)
    Zs = support_impedance(s, w)
    Zeq = Zf - Zf @ np.linalg.solve(Zf + Zs, Zf)
    Beq = None if Bf is None else np.linalg.solve(Zf + Zs, Zs @ np.asarray(Bf, float))
    return Zeq, Beq

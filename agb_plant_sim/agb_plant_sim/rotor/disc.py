"""Rigid disc: mass, diametral and polar inertia lumped at a node.

Per node DOF ``[x, y, ax, ay]`` (see :mod:`.timoshenko_beam`)::

    M += diag(m, m, Id, Id);   G[ax, ay] += Ip;  G[ay, ax] -= Ip

so that ``Id ax'' + Ip Omega ay' = M_x`` and ``Id ay'' - Ip Omega ax' = M_y``
(Friswell et al. 2010, §5.3, eqs. 5.27-5.28, with our sign of G in
``M q'' + Omega G q' + K q = f``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Disc", "annular_disc"]


@dataclass(frozen=True)
class Disc:
    node: int
    m: float      # kg
    Id: float     # diametral moment of inertia about the disc centre, kg m^2
    Ip: float     # polar moment of inertia, kg m^2

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """4x4 ``(M, G)`` blocks on the node's DOFs."""
        M = np.diag([self.m, self.m, self.Id, self.Id])
        G = np.zeros((4, 4))
        G[2, 3] = self.Ip
        G[3, 2] = -self.Ip
        return M, G


def annular_disc(node: int, m: float, od: float, bore: float, rho: float) -> tuple[Disc, float]:
    """Uniform annular disc of mass ``m``: thickness from ``m = rho pi/4 (od^2-bore^2) t``,
    ``Ip = m (ro^2 + ri^2)/2``, ``Id = m (3 (ro^2 + ri^2) + t^2)/12``.
    Returns ``(disc, thickness)``."""
    ro, ri = od / 2, bore / 2
    t = m / (rho * np.pi * (ro ** 2 - ri ** 2))
    Ip = 0.5 * m * (ro ** 2 + ri ** 2)
    Id = m * (3 * (ro ** 2 + ri ** 2) + t ** 2) / 12
    return Disc(node, m, Id, Ip), t

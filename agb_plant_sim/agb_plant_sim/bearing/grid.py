"""Finite-volume grid on the unwrapped film (theta, zeta = z/R), clustered at the orifices.

Cells are cell-centred. Circumferentially the grid is periodic over [0, 2 pi);
axially it spans [0, L/R], or [0, L/(2R)] when the mid-plane symmetry of a
bearing whose orifices all sit at mid-length is exploited (``half=True``).

Clustering: the face positions are the equal-increment points of the cumulative
integral of a cell-density function ``1 + a * sum_i exp(-(d_i / w)^2)``
(``d_i`` the (periodic) distance to orifice ``i``), so the cell size varies
smoothly (no abrupt size jumps that would degrade the second-order accuracy of
the two-point flux) and several cells fall across each 2 mm hole.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Grid", "clustered_faces"]


def clustered_faces(n: int, length: float, centres, width: float, amp: float,
                    periodic: bool) -> np.ndarray:
    """``n + 1`` face coordinates on ``[0, length]`` clustered at ``centres``.

    ``amp = 0`` gives a uniform grid; ``width`` is the Gaussian half-width of
    the refined band, ``amp`` the peak extra density (cell size ratio coarse /
    fine is about ``1 + amp``).
    """
    if n < 2:
        raise ValueError("need at least two cells")
    m = max(4000, 40 * n)
    x = np.linspace(0.0, length, m + 1)
    rho = np.ones_like(x)
    if amp > 0 and len(centres):
        for c in centres:
            d = x - c
            if periodic:
                d = (d + 0.5 * length) % length - 0.5 * length
            rho += amp * np.exp(-(d / width) ** 2)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(x))])
    cum /= cum[-1]
    faces = np.interp(np.linspace(0.0, 1.0, n + 1), cum, x)
    faces[0], faces[-1] = 0.0, length
    return faces


@dataclass
class Grid:
    """Cell-centred grid. Arrays: ``tf`` (n_t+1 theta faces), ``zf`` (n_z+1 zeta
    faces), ``tc``/``zc`` cell centres, ``dt``/``dz`` cell widths. ``half``: the
    axial domain ends at the mid-plane (symmetry, zero axial flux) instead of the
    second edge."""
    tf: np.ndarray
    zf: np.ndarray
    half: bool

    @property
    def nt(self) -> int:
        return len(self.tf) - 1

    @property
    def nz(self) -> int:
        return len(self.zf) - 1

    @property
    def n(self) -> int:
        return self.nt * self.nz

    @property
    def tc(self) -> np.ndarray:
        return 0.5 * (self.tf[1:] + self.tf[:-1])

    @property
    def zc(self) -> np.ndarray:
        return 0.5 * (self.zf[1:] + self.zf[:-1])

    @property
    def dt(self) -> np.ndarray:
        return np.diff(self.tf)

    @property
    def dz(self) -> np.ndarray:
        return np.diff(self.zf)

    @classmethod
    def build(cls, n_theta: int, n_z: int, length_over_radius: float,
              orifice_angles=(), orifice_radius_over_r: float = 0.05,
              cluster_amp: float = 3.0, cluster_width: float = 2.0,
              half: bool = True) -> Grid:
        """``n_z`` counts cells over the modelled axial extent (the half length
        when ``half``). ``cluster_width`` is in orifice radii."""
        w = cluster_width * orifice_radius_over_r
        tf = clustered_faces(n_theta, 2 * np.pi, list(orifice_angles), w, cluster_amp, True)
        lz = length_over_radius / 2 if half else length_over_radius
        zc = [lz] if half else [lz / 2]
        amp_z = cluster_amp if len(orifice_angles) else 0.0
        zf = clustered_faces(n_z, lz, zc, w, amp_z, False)
        return cls(tf, zf, half)

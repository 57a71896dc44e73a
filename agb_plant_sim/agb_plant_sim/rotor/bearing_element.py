"""Linear bearing elements: 2x2 stiffness and damping on a node's translations.

The force on the rotor is ``f = -(K q_xy + D q_xy')`` with ``q_xy = [x, y]`` of the
bearing node, ``K = [[kxx, kxy], [kyx, kyy]]`` (rows: force direction). The
coefficients may depend on the spin speed ``Omega`` (rad/s) and on the whirl
(excitation) frequency ``omega`` (rad/s), through

* constants (:class:`LinearBearing`),
* a callable ``f(Omega, omega) -> (K, D)`` (:class:`CallableBearing`), or
* a table over speed (and optionally over whirl frequency) interpolated
  linearly (:class:`TableBearing`), which is how the gas-bearing model's
  Lund perturbation coefficients (thesis eq. 3.9, ``K + i omega D``) will be fed.

``frequency_dependent`` tells the Campbell solver whether it must iterate each
mode to its own whirl frequency (``omega = Im lambda``) or may use ``omega = Omega``.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Bearing", "LinearBearing", "CallableBearing", "TableBearing"]


class Bearing(ABC):
    """A bearing acting on the translations of one node (abstract)."""
    node: int
    name: str = "bearing"
    frequency_dependent: bool = False

    @abstractmethod
    def coefficients(self, Omega: float, omega: float | None = None):
        """``(K, D)`` 2x2 arrays at spin ``Omega`` and whirl ``omega`` (rad/s);
        ``omega=None`` means synchronous (``omega = Omega``)."""


@dataclass
class LinearBearing(Bearing):
    node: int
    K: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    D: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    name: str = "bearing"
    frequency_dependent: bool = False

    def __post_init__(self):
        self.K = np.asarray(self.K, float).reshape(2, 2)
        self.D = np.asarray(self.D, float).reshape(2, 2)

    @classmethod
    def isotropic(cls, node, k, c=0.0, name="bearing"):
        return cls(node, np.eye(2) * k, np.eye(2) * c, name)

    def coefficients(self, Omega, omega=None):
        return self.K, self.D


@dataclass
class CallableBearing(Bearing):
    """``func(Omega, omega) -> (K, D)``; set ``frequency_dependent=True`` if the
    coefficients depend on ``omega`` (then the Campbell iterates per mode)."""
    node: int
    func: Callable
    name: str = "bearing"
    frequency_dependent: bool = False

    def coefficients(self, Omega, omega=None):
        K, D = self.func(Omega, Omega if omega is None else omega)
        return np.asarray(K, float).reshape(2, 2), np.asarray(D, float).reshape(2, 2)


@dataclass
class TableBearing(Bearing):
    """Coefficients tabulated over spin speed ``speeds`` (rad/s), shape
    ``K[n, 2, 2]``; or over speed and whirl frequency ``K[n, m, 2, 2]`` with
    ``freqs`` (rad/s). Linear interpolation, clamped at the ends."""
    node: int
    speeds: np.ndarray
    K: np.ndarray
    D: np.ndarray
    freqs: np.ndarray | None = None
    name: str = "bearing"

    def __post_init__(self):
        self.speeds = np.asarray(self.speeds, float)
        self.K = np.asarray(self.K, float)
        self.D = np.asarray(self.D, float)
        if self.freqs is not None:
            self.freqs = np.asarray(self.freqs, float)

    @property
    def frequency_dependent(self):
        return self.freqs is not None

    @staticmethod
    def _interp(x, xs, Y):
        flat = Y.reshape(len(xs), -1)
        out = np.array([np.interp(x, xs, flat[:, j]) for j in range(flat.shape[1])])
        return out.reshape(Y.shape[1:])

    def coefficients(self, Omega, omega=None):
        K = self._interp(Omega, self.speeds, self.K)
        D = self._interp(Omega, self.speeds, self.D)
        if self.freqs is not None:
            w = Omega if omega is None else omega
            K = self._interp(w, self.freqs, K)
            D = self._interp(w, self.freqs, D)
        return K, D

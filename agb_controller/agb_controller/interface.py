"""The interface every agb controller implements (PID, P, off, LQR state feedback).

The controller node and the run-up tools hold a :class:`Controller`; each
mode's class satisfies it structurally (``tests/agb_controller/test_interfaces.py`` checks
every mode that :func:`agb_controller.pid.build_controller` builds).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """A sampled two-channel controller.

    Attributes
    ----------
    ts : float
        Sample time [s].
    limit : float
        Output clamp: each command lies in [-limit, limit] [V].
    out : ndarray, shape (2,)
        Last (clamped) output, held while inputs are rejected [V].
    saturated : ndarray of bool, shape (2,)
        Channels whose unclamped output exceeded ``limit`` at the last update.
    """

    ts: float
    limit: float
    saturated: NDArray[np.bool_]

    @property
    def out(self) -> NDArray[np.float64]:
        """Last (clamped) output (ux, uy) [V]."""
        ...

    def update(self, e: ArrayLike) -> NDArray[np.float64]:
        """Command for one sample.

        Parameters
        ----------
        e : array_like, shape (2,)
            Error r - y (X, Y) [m].

        Returns
        -------
        ndarray, shape (2,)
            Clamped command (ux, uy) [V].
        """
        ...

    def reset(self) -> None:
        """Clear the state (integrators, filters, observer)."""
        ...

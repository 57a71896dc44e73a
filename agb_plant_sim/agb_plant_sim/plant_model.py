"""The interface every plant model implements behind :class:`agb_plant_sim.plant.PlantSimulation`
(``equivalent_2dof``, ``fe_linear``, ``fe_reduced``, ``fe_nonlinear``).

``tests/agb_controller/test_interfaces.py`` checks each model that ``plant.yaml``'s ``model``
selects against :class:`PlantModel`.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PlantModel"]


@runtime_checkable
class PlantModel(Protocol):
    """A sampled rotor-bearing model advanced one step at a time."""

    def step(self, u_eff: ArrayLike, f_disc: ArrayLike, omega: float) -> None:
        """Advance one sample.

        Parameters
        ----------
        u_eff : array_like, shape (4,)
            Effective valve voltages (bottom, top, left, right) [V].
        f_disc : array_like, shape (2,)
            External force on the disc (X, Y) [N].
        omega : float
            Spin speed [rad/s].
        """
        ...

    def disc(self) -> NDArray[np.float64]:
        """Disc displacement.

        Returns
        -------
        ndarray, shape (2,)
            (X, Y) [m].
        """
        ...

    def journal(self) -> NDArray[np.float64] | None:
        """Journal displacement in the gas bearing.

        Returns
        -------
        ndarray, shape (2,), or None
            (X, Y) [m]; None if the model has no journal state.
        """
        ...

    def film_force(self) -> NDArray[np.float64] | None:
        """Film force on the journal.

        Returns
        -------
        ndarray, shape (2,), or None
            (X, Y) [N]; None if the model has none.
        """
        ...

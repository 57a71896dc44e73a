"""Rotor finite-element model of the active-gas-bearing rig (pure numpy/scipy).

* :mod:`.timoshenko_beam` - rotating Timoshenko shaft element (M, K, G)
* :mod:`.disc` - rigid disc
* :mod:`.bearing_element` - linear 2x2 bearing elements (constant, callable, table)
* :mod:`.assembly` - :class:`RotorModel`, global matrices; DOF order per node
  ``[x, y, theta_x, theta_y]``, nodes 0-based from the disc end
* :mod:`.modal`, :mod:`.campbell`, :mod:`.unbalance` - analyses
* :mod:`.rig` - the thesis rig from ``config/rotor.yaml``
"""
from .assembly import RotorModel, dof_index
from .bearing_element import CallableBearing, LinearBearing, TableBearing
from .campbell import campbell, critical_speeds
from .disc import Disc, annular_disc
from .modal import ModalResult, modal
from .unbalance import unbalance_response

__all__ = ["RotorModel", "dof_index", "LinearBearing", "CallableBearing", "TableBearing",
           "Disc", "annular_disc", "modal", "ModalResult", "campbell", "critical_speeds",
           "unbalance_response"]

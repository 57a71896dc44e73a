"""Active gas bearing: modified Reynolds equation (MRE) with orifice injection.

Pure numpy/scipy core (no rclpy). See ``model.GasBearing`` for the public API,
``reynolds`` for the finite-volume discretisation and Newton solver,
``injection`` for orifice profiles and discharge coefficients,
``perturbation`` for Lund's K, D and the actuator sensitivity B*,
``equilibrium`` for the static journal equilibrium and ``table`` for cached
coefficient tables.
"""
from .config import BearingConfig
from .model import INJECTORS, Coefficients, Equilibrium, GasBearing, StaticResult, rpm_to_rad

__all__ = ["GasBearing", "BearingConfig", "StaticResult", "Equilibrium", "Coefficients", "INJECTORS", "rpm_to_rad"]

"""Moved (issue 13): parameter files to :mod:`agb_common.params`, the
calibration set to :mod:`agb_plant_sim.calibration`. This module re-exports
both so the old imports keep working; new code imports from those."""
from __future__ import annotations

from typing import Any

from agb_common import params as _params
from agb_common.params import (ENTRY_POINT_GROUP, ParamError, Params, config_packages, config_path, load,
                               owner_of, parse_override)
from agb_plant_sim import calibration as _calibration
from agb_plant_sim.calibration import (CALIBRATED_FILES, CALIBRATION_ENV, active_calibration,
                                       calibration_digest, calibration_overrides)

__all__ = ["ParamError", "Params", "load", "config_path", "parse_override", "config_packages", "owner_of",
           "ENTRY_POINT_GROUP", "active_calibration", "calibration_overrides", "calibration_digest",
           "CALIBRATION_ENV", "CALIBRATED_FILES"]

_calibration_doc = _calibration.calibration_doc
_CALIBRATED_FILES = CALIBRATED_FILES
_yaml_load = _params.yaml_load


def __getattr__(name: str) -> Any:
    return getattr(_params, name)

"""The calibration set in force (``config/calibration.yaml``).

A calibration set is a list of ``KEY=VALUE`` overrides per parameter file of
this package (``bearing``, ``rotor``, ``plant``, ``valve``); the set in force
is ``$AGB_CALIBRATION`` or the file's ``active``. :func:`apply_calibration` is
this package's load hook (entry point ``agb.config``): every one of those
files loaded by name comes with the set's overrides.
"""
from __future__ import annotations

import hashlib
import json
import os
from typing import Any

import yaml

from agb_common.params import ParamError, Params, config_path, yaml_load

__all__ = ["CALIBRATION_ENV", "CALIBRATED_FILES", "active_calibration", "calibration_overrides",
           "calibration_digest", "calibration_doc", "apply_calibration"]

#: environment variable selecting the calibration set (``nominal``, ``fitted``, ...);
#: ``agb --set calibration=NAME`` sets it
CALIBRATION_ENV = "AGB_CALIBRATION"

#: parameter files a calibration set may change (by short name)
CALIBRATED_FILES = ("bearing", "rotor", "plant", "valve")


def calibration_doc() -> dict[str, Any]:
    """The calibration file as a mapping (``active``, ``sets``, and ``_path``: the file).

    Returns
    -------
    dict
        The parsed YAML plus ``_path``.
    """
    path = config_path("agb_plant_sim:calibration")
    try:
        doc = yaml_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParamError(str(path), None, f"cannot read the calibration file: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("sets"), dict):
        raise ParamError(str(path), "sets", "expected a mapping of calibration sets")
    return doc | {"_path": str(path)}


def active_calibration() -> str:
    """Name of the calibration set in force.

    Returns
    -------
    str
        ``$AGB_CALIBRATION``, else ``active`` of ``config/calibration.yaml``.
    """
    doc = calibration_doc()
    name = os.environ.get(CALIBRATION_ENV) or doc.get("active")
    if name not in doc["sets"]:
        raise ParamError(doc["_path"], "active" if not os.environ.get(CALIBRATION_ENV) else CALIBRATION_ENV,
                         f"unknown calibration set {name!r} (have {sorted(doc['sets'])})")
    return str(name)


def calibration_overrides(file: str, name: str | None = None) -> list[str]:
    """Overrides that a calibration set applies to one parameter file.

    Parameters
    ----------
    file : str
        Short name of the file, e.g. ``"bearing"``.
    name : str, optional
        Calibration set (default: the one in force).

    Returns
    -------
    list of str
        ``KEY=VALUE`` overrides.
    """
    doc = calibration_doc()
    name = active_calibration() if name is None else name
    if name not in doc["sets"]:
        raise ParamError(doc["_path"], f"sets.{name}", "unknown calibration set")
    entry = (doc["sets"][name] or {}).get("overrides") or {}
    ov = entry.get(file) or []
    if not isinstance(ov, list) or not all(isinstance(x, str) for x in ov):
        raise ParamError(doc["_path"], f"sets.{name}.overrides.{file}", "expected a list of KEY=VALUE strings")
    return list(ov)


def calibration_digest() -> str:
    """Hash of the active calibration set's overrides.

    For in-process caches that key on one file's digest but read the
    calibrated files too.

    Returns
    -------
    str
        16 hex digits.
    """
    name = active_calibration()
    blob = json.dumps({f: calibration_overrides(f, name) for f in CALIBRATED_FILES}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def apply_calibration(short: str, params: Params) -> Params:
    """Load hook of agb_plant_sim's parameter files (entry point ``agb.config``).

    Parameters
    ----------
    short : str
        Short name of the file loaded.
    params : Params
        Its values as read.

    Returns
    -------
    Params
        With the active calibration set's overrides for the file (unchanged
        for a file the calibration does not touch).
    """
    if short not in CALIBRATED_FILES:
        return params
    cal = calibration_overrides(short)
    return params.with_overrides(cal) if cal else params

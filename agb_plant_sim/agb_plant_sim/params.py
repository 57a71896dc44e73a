"""Parameter files: YAML with provenance comments, dotted-key overrides.

Every physical parameter of agb lives in a YAML file under
``<package>/config/``; the comment beside each value says where it comes from
(thesis table/figure, calibration, or assumption). ``load`` reads one of them
(by short name or path), applies ``KEY=VALUE`` overrides such as
``bearing.clearance=25e-6`` and returns a :class:`Params` whose accessors
raise :class:`ParamError` naming the file and the key.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any
from collections.abc import Iterable, Mapping

import yaml

__all__ = ["ParamError", "Params", "load", "config_path", "parse_override",
           "active_calibration", "calibration_overrides", "calibration_digest", "CALIBRATION_ENV"]

#: environment variable selecting the calibration set (``nominal``, ``fitted``, ...);
#: ``agb --set calibration=NAME`` sets it
CALIBRATION_ENV = "AGB_CALIBRATION"

#: package that owns each short parameter-file name
_OWNERS = ("agb_plant_sim", "agb_controller", "agb_identification", "agb_tools")


class _Loader(yaml.SafeLoader):
    """SafeLoader reading YAML 1.2 floats: PyYAML (YAML 1.1) takes ``1e-6`` or
    ``-0.18e6`` (no dot or no exponent sign) for strings, a trap in a file of
    physical constants."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def _yaml_load(text: str):
    return yaml.load(text, Loader=_Loader)


class ParamError(ValueError):
    """A parameter file is missing, malformed, or lacks/contains a bad key."""

    def __init__(self, source: str, key: str | None, message: str):
        self.source, self.key = source, key
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


def config_path(name: str) -> Path:
    """Path of parameter file ``name`` (e.g. ``"rotor"`` or ``"rotor.yaml"``)
    searched in the ``config/`` folder of each agb package; a path that exists
    is returned unchanged."""
    p = Path(name)
    if p.exists() or len(p.parts) > 1:          # an explicit path
        if not p.is_file():
            raise ParamError(str(name), None, "parameter file not found")
        return p
    fname = p.name if p.suffix else f"{name}.yaml"
    for pkg in _OWNERS:
        try:
            cand = resources.files(pkg) / "config" / fname
        except ModuleNotFoundError:
            continue
        if cand.is_file():
            return Path(str(cand))
    raise ParamError(str(name), None, "parameter file not found "
                     f"(looked for config/{fname} in {', '.join(_OWNERS)})")


def parse_override(text: str) -> tuple[str, Any]:
    """``"a.b=1e-6"`` -> ``("a.b", 1e-06)``; the value is read as YAML."""
    if "=" not in text:
        raise ParamError("--set", text, "override must look like KEY=VALUE")
    key, val = text.split("=", 1)
    key = key.strip()
    if not key:
        raise ParamError("--set", text, "empty key")
    try:
        value = _yaml_load(val)
    except yaml.YAMLError as exc:
        raise ParamError("--set", key, f"value {val!r} is not valid YAML: {exc}") from None
    return key, value


class Params(Mapping):
    """Read-only nested parameters with typed, error-naming accessors."""

    def __init__(self, data: Mapping, source: str = "<dict>", prefix: str = ""):
        self._data = dict(data)
        self.source = source
        self.prefix = prefix

    # Mapping protocol -------------------------------------------------
    def __getitem__(self, key):
        return self.get_any(key)

    def __iter__(self):
        return iter(self._data)

    def __len__(self):
        return len(self._data)

    def _full(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def get_any(self, key: str, default: Any = ...) -> Any:
        node: Any = self._data
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                if default is not ...:
                    return default
                raise ParamError(self.source, self._full(key), "missing key")
            node = node[part]
        if isinstance(node, Mapping):
            return Params(node, self.source, self._full(key) + ".")
        return node

    def section(self, key: str) -> Params:
        node = self.get_any(key)
        if not isinstance(node, Params):
            raise ParamError(self.source, self._full(key), "expected a section (mapping)")
        return node

    def float(self, key: str, default: Any = ..., *, positive: bool = False,
              nonnegative: bool = False, lo: float | None = None,
              hi: float | None = None) -> float:
        raw = self.get_any(key, default)
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ParamError(self.source, self._full(key), f"expected a number, got {raw!r}")
        v = float(raw)
        if not math.isfinite(v):
            raise ParamError(self.source, self._full(key), f"must be finite, got {v}")
        if positive and v <= 0:
            raise ParamError(self.source, self._full(key), f"must be > 0, got {v}")
        if nonnegative and v < 0:
            raise ParamError(self.source, self._full(key), f"must be >= 0, got {v}")
        if lo is not None and v < lo or hi is not None and v > hi:
            raise ParamError(self.source, self._full(key), f"must lie in [{lo}, {hi}], got {v}")
        return v

    def int(self, key: str, default: Any = ..., *, lo: int | None = None,
            hi: int | None = None) -> int:
        raw = self.get_any(key, default)
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ParamError(self.source, self._full(key), f"expected an integer, got {raw!r}")
        if lo is not None and raw < lo or hi is not None and raw > hi:
            raise ParamError(self.source, self._full(key), f"must lie in [{lo}, {hi}], got {raw}")
        return raw

    def bool(self, key: str, default: Any = ...) -> bool:
        raw = self.get_any(key, default)
        if not isinstance(raw, bool):
            raise ParamError(self.source, self._full(key), f"expected true/false, got {raw!r}")
        return raw

    def str(self, key: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        raw = self.get_any(key, default)
        if not isinstance(raw, str):
            raise ParamError(self.source, self._full(key), f"expected a string, got {raw!r}")
        if choices is not None and raw not in tuple(choices):
            raise ParamError(self.source, self._full(key),
                             f"must be one of {sorted(choices)}, got {raw!r}")
        return raw

    def floats(self, key: str, n: int | None = None, *, positive: bool = False) -> list[float]:
        raw = self.get_any(key)
        if not isinstance(raw, (list, tuple)):
            raise ParamError(self.source, self._full(key), f"expected a list of numbers, got {raw!r}")
        out = []
        for i, x in enumerate(raw):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ParamError(self.source, f"{self._full(key)}[{i}]", f"expected a finite number, got {x!r}")
            if positive and x <= 0:
                raise ParamError(self.source, f"{self._full(key)}[{i}]", f"must be > 0, got {x}")
            out.append(float(x))
        if n is not None and len(out) != n:
            raise ParamError(self.source, self._full(key), f"expected {n} values, got {len(out)}")
        return out

    def strings(self, key: str, default: Any = ...) -> list[str]:
        """A list of strings, e.g. ``KEY=VALUE`` overrides of another file; a
        missing key or null gives ``default`` (``[]`` if not given)."""
        raw = self.get_any(key, [] if default is ... else default)
        if raw is None:
            return []
        if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
            raise ParamError(self.source, self._full(key), f"expected a list of strings, got {raw!r}")
        return list(raw)

    def to_dict(self) -> dict:
        return copy.deepcopy(self._data)

    def digest(self) -> str:
        """Stable hash of the values (for caches keyed on parameters)."""
        blob = json.dumps(self._data, sort_keys=True, default=repr).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any]) -> Params:
        data = copy.deepcopy(self._data)
        items = overrides.items() if isinstance(overrides, Mapping) else map(parse_override, overrides)
        for key, value in items:
            node = data
            parts = key.split(".")
            for part in parts[:-1]:
                nxt = node.get(part)
                if nxt is None:
                    nxt = node[part] = {}
                if not isinstance(nxt, dict):
                    raise ParamError(self.source, key, f"cannot override inside non-section {part!r}")
                node = nxt
            if parts[-1] not in node:
                raise ParamError(self.source, key, "unknown key (no such parameter to override)")
            node[parts[-1]] = value
        return Params(data, self.source, self.prefix)


def _calibration_doc() -> dict:
    path = config_path("calibration")
    try:
        doc = _yaml_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParamError(str(path), None, f"cannot read the calibration file: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("sets"), dict):
        raise ParamError(str(path), "sets", "expected a mapping of calibration sets")
    return doc | {"_path": str(path)}


def active_calibration() -> str:
    """Name of the calibration set in force: ``$AGB_CALIBRATION``, else
    ``active`` of ``config/calibration.yaml``."""
    import os
    doc = _calibration_doc()
    name = os.environ.get(CALIBRATION_ENV) or doc.get("active")
    if name not in doc["sets"]:
        raise ParamError(doc["_path"], "active" if not os.environ.get(CALIBRATION_ENV) else CALIBRATION_ENV,
                         f"unknown calibration set {name!r} (have {sorted(doc['sets'])})")
    return str(name)


def calibration_overrides(file: str, name: str | None = None) -> list[str]:
    """``KEY=VALUE`` overrides that calibration set ``name`` (default: the active
    one) applies to parameter file ``file`` (short name, e.g. ``"bearing"``)."""
    doc = _calibration_doc()
    name = active_calibration() if name is None else name
    if name not in doc["sets"]:
        raise ParamError(doc["_path"], f"sets.{name}", "unknown calibration set")
    entry = (doc["sets"][name] or {}).get("overrides") or {}
    ov = entry.get(file) or []
    if not isinstance(ov, list) or not all(isinstance(x, str) for x in ov):
        raise ParamError(doc["_path"], f"sets.{name}.overrides.{file}", "expected a list of KEY=VALUE strings")
    return list(ov)


def calibration_digest() -> str:
    """Hash of the active calibration set's overrides (for in-process caches that
    key on one file's digest but read the calibrated files too)."""
    name = active_calibration()
    blob = json.dumps({f: calibration_overrides(f, name) for f in _CALIBRATED_FILES}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


#: parameter files a calibration set may change (by short name)
_CALIBRATED_FILES = ("bearing", "rotor", "plant", "valve")


def load(name: str | Path, overrides: Iterable[str] | Mapping[str, Any] | None = None) -> Params:
    """Load parameter file ``name`` and apply the active calibration set's
    overrides for it (short names in ``bearing, rotor, plant, valve``; see
    ``config/calibration.yaml``), then ``overrides``."""
    path = config_path(str(name))
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError(str(path), None, f"cannot read: {exc.strerror}") from None
    try:
        data = _yaml_load(text)
    except yaml.YAMLError as exc:
        raise ParamError(str(path), None, f"malformed YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ParamError(str(path), None, "top level must be a mapping of sections")
    params = Params(data, str(path))
    short = str(name)[:-5] if str(name).endswith(".yaml") else str(name)
    if short in _CALIBRATED_FILES and len(Path(str(name)).parts) == 1:
        cal = calibration_overrides(short)
        if cal:
            params = params.with_overrides(cal)
    return params.with_overrides(overrides) if overrides else params

"""Parameter files: YAML with provenance comments, dotted-key overrides.

Every physical parameter of agb lives in a YAML file under
``<package>/config/``; the comment beside each value says where it comes from
(thesis table/figure, calibration, or assumption). :func:`load` reads one of
them, applies ``KEY=VALUE`` overrides such as ``bearing.clearance=25e-6`` and
returns a :class:`Params` whose accessors raise :class:`ParamError` naming the
file and the key.

Config folders are registered, not listed here: each package that owns
parameter files declares an entry point in the group ``agb.config`` (in
``pyproject.toml`` and the colcon ``setup.py``) whose name is the package and
whose value is the package itself, or a hook ``(short_name, Params) -> Params``
applied to every file of that package loaded by name (agb_plant_sim's applies
the calibration set in force). A file is named ``"<package>:<name>"``
(``"agb_plant_sim:plant"``); inside its own package, and for a user at the
command line, the short ``"plant"`` is enough (it must be unique over the
registered packages); a path is read as it is (no hook).
"""
from __future__ import annotations

import builtins
import copy
import hashlib
import json
import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from functools import cache, lru_cache
from importlib import import_module, resources
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import yaml

__all__ = ["ParamError", "Params", "load", "config_path", "parse_override", "config_packages",
           "owner_of", "ENTRY_POINT_GROUP", "LoadHook"]

#: entry point group in which a package registers its ``config/`` folder
ENTRY_POINT_GROUP = "agb.config"

#: hook of a config package: ``(short name, Params) -> Params``
LoadHook = Callable[[str, "Params"], "Params"]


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


def yaml_load(text: str) -> Any:
    """Parse YAML text with YAML 1.2 floats (``1e-6`` is a float, not a string).

    Parameters
    ----------
    text : str
        YAML.

    Returns
    -------
    object
        The document.
    """
    doc = _PARSED.get(text, _MISSING)
    if doc is _MISSING:
        doc = yaml.load(text, Loader=_Loader)
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.pop(next(iter(_PARSED)))        # the oldest entry
        _PARSED[text] = doc
    return copy.deepcopy(doc)       # a fresh document per call, as a parse gives


#: parsed documents by their text (issue 10: a run-up's nodes load the same few files ~25
#: times, PyYAML's pure-Python parser ~5-15 ms a file); each call gets a deep copy
_PARSED: dict[str, Any] = {}
_PARSED_MAX = 128
_MISSING = object()

_yaml_load = yaml_load


class ParamError(ValueError):
    """A parameter file is missing, malformed, or lacks/contains a bad key."""

    def __init__(self, source: str, key: str | None, message: str):
        self.source, self.key = source, key
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


@lru_cache(maxsize=1)
def config_packages() -> dict[str, str]:
    """Registered config packages: package name -> entry point value (the
    package, or ``module:hook``), from the entry point group ``agb.config``.

    Returns
    -------
    dict of str to str
        In name order.
    """
    eps = entry_points(group=ENTRY_POINT_GROUP)
    return {ep.name: ep.value for ep in sorted(eps, key=lambda e: e.name)}


@cache
def _hook(package: str) -> LoadHook | None:
    value = config_packages()[package]
    if ":" not in value:
        return None
    mod, attr = value.split(":", 1)
    hook = getattr(import_module(mod), attr)
    if not callable(hook):
        raise TypeError(f"entry point {package} = {value}: not callable")
    return hook  # type: ignore[no-any-return]


def _package_file(package: str, fname: str) -> Path | None:
    try:
        cand = resources.files(package) / "config" / fname
    except ModuleNotFoundError:
        return None
    return Path(str(cand)) if cand.is_file() else None


def _resolve(name: str) -> tuple[Path, str | None, str]:
    """(path, owning package or None for an explicit path, short name)."""
    p = Path(name)
    if ":" not in name and (p.exists() or len(p.parts) > 1):          # an explicit path
        if not p.is_file():
            raise ParamError(str(name), None, "parameter file not found")
        return p, None, p.stem
    owners = config_packages()
    package, _, short = name.rpartition(":")
    short = short[:-5] if short.endswith(".yaml") else short
    fname = f"{short}.yaml"
    if package:
        if package not in owners:
            raise ParamError(name, None, f"{package!r} registers no config folder "
                             f"(registered: {', '.join(owners) or 'none'})")
        found = _package_file(package, fname)
        if found is None:
            raise ParamError(name, None, f"parameter file not found (looked for config/{fname} in {package})")
        return found, package, short
    hits = [(f, pkg) for pkg in owners if (f := _package_file(pkg, fname)) is not None]
    if not hits:
        raise ParamError(str(name), None, "parameter file not found "
                         f"(looked for config/{fname} in {', '.join(owners) or 'no registered package'})")
    if len(hits) > 1:
        raise ParamError(str(name), None, f"ambiguous short name: in {', '.join(p for _, p in hits)}; "
                         "say <package>:<name>")
    return hits[0][0], hits[0][1], short


def config_path(name: str | Path) -> Path:
    """Path of a parameter file.

    Parameters
    ----------
    name : str or Path
        ``"<package>:<name>"`` (e.g. ``"agb_plant_sim:rotor"``), a short name
        (``"rotor"`` or ``"rotor.yaml"``, unique over the registered packages)
        or a path (returned unchanged if it is a file).

    Returns
    -------
    Path
        The file.

    Raises
    ------
    ParamError
        No such file, or a short name found in more than one package.
    """
    return _resolve(str(name))[0]


def owner_of(name: str | Path) -> str | None:
    """Package whose ``config/`` holds a parameter file.

    Parameters
    ----------
    name : str or Path
        As for :func:`config_path`.

    Returns
    -------
    str or None
        The package; None for an explicit path.
    """
    return _resolve(str(name))[1]


def parse_override(text: str) -> tuple[str, Any]:
    """Split one ``KEY=VALUE`` override, reading the value as YAML.

    Parameters
    ----------
    text : str
        E.g. ``"a.b=1e-6"``.

    Returns
    -------
    tuple of (str, object)
        E.g. ``("a.b", 1e-06)``.

    Raises
    ------
    ParamError
        No ``=``, an empty key, or a value that is not YAML.
    """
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


class Params(Mapping[str, Any]):
    """Read-only nested parameters with typed, error-naming accessors."""

    def __init__(self, data: Mapping[str, Any], source: str = "<dict>", prefix: str = "") -> None:
        self._data = dict(data)
        self.source = source
        self.prefix = prefix

    # Mapping protocol -------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        return self.get_any(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def _full(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def get_any(self, key: str, default: Any = ...) -> Any:
        """Any value, or a :class:`Params` for a section.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value when the key is missing (default: the key is required).

        Returns
        -------
        object
            The value as read from YAML (a section as :class:`Params`).
        """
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
        """A section (mapping) of these parameters.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.

        Returns
        -------
        Params
            Its keys are named with this prefix in errors.
        """
        node = self.get_any(key)
        if not isinstance(node, Params):
            raise ParamError(self.source, self._full(key), "expected a section (mapping)")
        return node

    def float(self, key: str, default: Any = ..., *, positive: bool = False,
              nonnegative: bool = False, lo: float | None = None,
              hi: float | None = None) -> float:
        """A finite number, optionally range-checked.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value when the key is missing (default: the key is required).
        positive, nonnegative : bool
            Require > 0, >= 0.
        lo, hi : float, optional
            Inclusive bounds [unit of the value].

        Returns
        -------
        float
            The value [its unit, given in the file's comment].
        """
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
        """An integer (not a bool), optionally range-checked.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value when the key is missing (default: the key is required).
        lo, hi : int, optional
            Inclusive bounds.

        Returns
        -------
        int
            The value.
        """
        raw = self.get_any(key, default)
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ParamError(self.source, self._full(key), f"expected an integer, got {raw!r}")
        if lo is not None and raw < lo or hi is not None and raw > hi:
            raise ParamError(self.source, self._full(key), f"must lie in [{lo}, {hi}], got {raw}")
        return raw

    def bool(self, key: str, default: Any = ...) -> bool:
        """A ``true``/``false`` value.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value when the key is missing (default: the key is required).

        Returns
        -------
        bool
            The value.
        """
        raw = self.get_any(key, default)
        if not isinstance(raw, bool):
            raise ParamError(self.source, self._full(key), f"expected true/false, got {raw!r}")
        return raw

    def str(self, key: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        """A string, optionally one of ``choices``.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value when the key is missing (default: the key is required).
        choices : iterable of str, optional
            The valid values.

        Returns
        -------
        str
            The value.
        """
        raw = self.get_any(key, default)
        if not isinstance(raw, str):
            raise ParamError(self.source, self._full(key), f"expected a string, got {raw!r}")
        if choices is not None and raw not in tuple(choices):
            raise ParamError(self.source, self._full(key),
                             f"must be one of {sorted(choices)}, got {raw!r}")
        return raw

    def floats(self, key: builtins.str, n: builtins.int | None = None, *,
               positive: builtins.bool = False) -> list[builtins.float]:
        """A list of finite numbers.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        n : int, optional
            Required length.
        positive : bool
            Require every value > 0.

        Returns
        -------
        list of float
            The values [their unit, given in the file's comment].
        """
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

    def strings(self, key: builtins.str, default: Any = ...) -> list[builtins.str]:
        """A list of strings, e.g. ``KEY=VALUE`` overrides of another file.

        Parameters
        ----------
        key : str
            Dotted key below this section, e.g. ``"bearing.clearance"``.
        default : optional
            Value for a missing key or null (default ``[]``).

        Returns
        -------
        list of str
            The strings.
        """
        raw = self.get_any(key, [] if default is ... else default)
        if raw is None:
            return []
        if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
            raise ParamError(self.source, self._full(key), f"expected a list of strings, got {raw!r}")
        return list(raw)

    def to_dict(self) -> dict[builtins.str, Any]:
        """A deep copy of the values as plain dicts and lists.

        Returns
        -------
        dict
            The values.
        """
        return copy.deepcopy(self._data)

    def digest(self) -> builtins.str:
        """Stable hash of the values (for caches keyed on parameters).

        Returns
        -------
        str
            16 hex digits.
        """
        blob = json.dumps(self._data, sort_keys=True, default=repr).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def with_overrides(self, overrides: Iterable[builtins.str] | Mapping[builtins.str, Any]) -> Params:
        """A copy with overrides applied; every overridden key must exist.

        Parameters
        ----------
        overrides : iterable of str or mapping
            ``KEY=VALUE`` strings (values read as YAML) or ``{key: value}``.

        Returns
        -------
        Params
            The new values (same source and prefix).
        """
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


def load(name: str | Path, overrides: Iterable[str] | Mapping[str, Any] | None = None) -> Params:
    """Load a parameter file and apply overrides.

    Parameters
    ----------
    name : str or Path
        ``"<package>:<name>"``, a short name or a path (see :func:`config_path`).
        A file loaded by name passes through its package's hook first (for
        agb_plant_sim: the overrides of the calibration set in force, see
        ``config/calibration.yaml``); a path does not.
    overrides : iterable of str or mapping, optional
        ``KEY=VALUE`` strings (values read as YAML) or a mapping, applied last.

    Returns
    -------
    Params
        The values, with accessors that raise :class:`ParamError` naming the
        file and the key.

    Raises
    ------
    ParamError
        Missing or malformed file, or an override of an unknown key.
    """
    path, package, short = _resolve(str(name))
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError(str(path), None, f"cannot read: {exc.strerror}") from None
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        raise ParamError(str(path), None, f"malformed YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ParamError(str(path), None, "top level must be a mapping of sections")
    params = Params(data, str(path))
    hook = _hook(package) if package is not None else None
    if hook is not None:
        params = hook(short, params)
    return params.with_overrides(overrides) if overrides else params

"""Small helpers shared by the agb nodes (needs rclpy; the cores do not).

* QoS profiles of every agb topic (:mod:`agb_common.qos`, re-exported);
* :class:`Spec` / :func:`declare_params`: typed ROS parameters with ranges,
  validated at start-up (a bad value is a :class:`ParamError`: one line and
  exit status 2 through :func:`run_node`) and at run time (an on-set callback
  that validates, applies, or refuses with a reason);
* :func:`run_node`: the ``main()`` of every node: init, spin until shutdown
  or until the node says it is done, clean up on SIGINT/SIGTERM;
* :func:`stamp`, :func:`message_type`, :func:`load_node_params`;
* :func:`enum_values` / :func:`check_enum`: the values of a message's
  ``PREFIX_*`` constants (agb_msgs' enums, e.g. ``ControllerStatus.MODE_*``)
  and the check of a string field against them.

The QoS profiles are in :mod:`agb_common.qos` (re-exported here).
"""
from __future__ import annotations

import importlib
import math
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agb_common import dds_profile

dds_profile.ensure()       # before rclpy creates a participant (see agb_common/qos.py)

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402

from agb_common.param_meta import file_meta, interval_text  # noqa: E402
from agb_common.params import ParamError, Params, load  # noqa: E402
from agb_common.qos import (  # noqa: E402
    COMMAND_PUB,
    COMMAND_SUB,
    EVENT_PUB,
    EVENT_SUB,
    STATE_PUB,
    STATE_SUB,
    STREAM_DEPTH,
    STREAM_PUB,
    STREAM_SUB,
)

__all__ = ["run_node", "make_executor", "stamp", "message_type", "load_node_params", "Spec", "declare_params",
           "enum_values", "check_enum",
           "STREAM_DEPTH", "STREAM_PUB", "STREAM_SUB", "COMMAND_PUB", "COMMAND_SUB",
           "STATE_PUB", "STATE_SUB", "EVENT_PUB", "EVENT_SUB"]


def stamp(t: float) -> Time:
    sec = int(t // 1)
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def message_type(name: str) -> Any:
    """``"agb_msgs/msg/DiscDisplacement"`` -> the class (no rosidl_runtime_py in the wheels)."""
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def enum_values(cls: Any, prefix: str) -> tuple[str, ...]:
    """Values of the ``PREFIX_*`` constants of a message (or service request) class,
    in the order of the ``.msg``/``.srv`` file: ``enum_values(ControllerStatus, "MODE")``."""
    head = prefix + "_"
    vals = tuple(v for k, v in vars(cls).items() if k.startswith(head) and k[len(head):].isupper()
                 and isinstance(v, str))
    if not vals:
        raise ValueError(f"{cls.__name__} has no {prefix}_* constants")
    return vals


def check_enum(cls: Any, prefix: str, value: Any, what: str) -> str:
    """``value`` if it is one of ``cls``'s ``PREFIX_*`` constants, else ValueError in one line
    naming ``what``, the value and the valid ones."""
    vals = enum_values(cls, prefix)
    if value not in vals:
        shown = ", ".join(repr(v) if v == "" else v for v in vals)
        raise ValueError(f"{what} {value!r} is not one of {cls.__name__}.{prefix}_*: {shown}")
    return str(value)


# ---------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------
@dataclass
class Spec:
    """One ROS parameter of a node: name, default (its type is the parameter's
    type), description, unit, and what values are valid.

    ``unit`` is the value's unit (``"-"`` for a pure number; strings and
    booleans default to ``"-"``); the descriptor's description starts with it
    in brackets (``[s] wall time ...``). ``lo``/``hi`` bound numbers (inclusive;
    ``lo_open``/``hi_open`` make a bound exclusive, e.g. a positive duration)
    and ``why`` says where the range comes from (the physics, a thesis value,
    a choice); the descriptor carries a ``FloatingPointRange`` /
    ``IntegerRange`` (an open side as +/-inf), so ROS itself refuses a value
    outside. ``choices`` lists the valid strings, ``runtime`` names a method
    of the node that applies a change while it runs (it may raise ValueError
    to refuse it); without one the parameter is fixed after start-up:
    declared read-only unless ``read_only=False`` is given (then a change is
    refused with the reason by the on-set callback).
    """
    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] | None = None
    runtime: str | Callable[..., Any] | None = None
    read_only: bool | None = None  # declared read-only (ROS refuses a change itself); None: without runtime
    length: int | None = None      # number lists: exactly this many values
    unit: str | None = None        # "-": a pure number; None: strings/booleans "-", numbers unknown
    hi_open: bool = False
    why: str = ""                  # provenance of lo/hi

    @property
    def unit_text(self) -> str | None:
        """The unit as the descriptor shows it (None for a number without one)."""
        if self.unit is not None:
            return self.unit
        return "-" if self.kind in ("bool", "str", "bool[]", "str[]") else None

    def _bounds_error(self, v: float, each: bool) -> str | None:
        lo_bad = self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo)
        hi_bad = self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi)
        if not (lo_bad or hi_bad):
            return None
        op, b = (">" if self.lo_open else ">=", self.lo) if lo_bad else ("<" if self.hi_open else "<=", self.hi)
        why = f" ({self.why})" if self.why else ""
        return f"{'values must' if each else 'must'} be {op} {b:g}{why}, got {v:g}"

    @property
    def kind(self) -> str:
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "int"
        if isinstance(d, float):
            return "float"
        if isinstance(d, str):
            return "str"
        if isinstance(d, list):
            if d and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in d):
                return "int[]" if all(isinstance(x, int) for x in d) else "float[]"
            if d and all(isinstance(x, bool) for x in d):
                return "bool[]"
            return "str[]"
        raise TypeError(f"unsupported parameter default {d!r}")

    def check(self, value: Any) -> Any:
        """The value converted to this parameter's type, or ValueError with a
        one-line reason (without the parameter's name)."""
        k = self.kind
        if k == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"expected true or false, got {value!r}")
            return value
        if k in ("int", "float"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"expected {'an integer' if k == 'int' else 'a number'}, got {value!r}")
            if k == "int" and not isinstance(value, int):
                raise ValueError(f"expected an integer, got {value!r}")
            v = int(value) if k == "int" else float(value)
            if not math.isfinite(v):
                raise ValueError(f"must be finite, got {v}")
            err = self._bounds_error(v, each=False)
            if err:
                raise ValueError(err)
            return v
        if k == "str":
            if not isinstance(value, str):
                raise ValueError(f"expected a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ValueError(f"must be one of {', '.join(self.choices)}; got {value!r}")
            return value
        if k in ("float[]", "int[]", "bool[]"):
            value = list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value
            if not isinstance(value, list):
                raise ValueError(f"expected a list, got {value!r}")
            if self.length is not None and len(value) != self.length:
                raise ValueError(f"expected {self.length} values, got {len(value)}")
            if k == "bool[]":
                if not all(isinstance(x, bool) for x in value):
                    raise ValueError(f"expected true/false values, got {value!r}")
                return value
            out = []
            for x in value:
                if isinstance(x, bool) or not isinstance(x, (int, float)) or (k == "int[]" and not isinstance(x, int)):
                    raise ValueError(f"expected {'integers' if k == 'int[]' else 'numbers'}, got {value!r}")
                x = int(x) if k == "int[]" else float(x)
                if not math.isfinite(x):
                    raise ValueError(f"values must be finite, got {value!r}")
                err = self._bounds_error(x, each=True)
                if err:
                    raise ValueError(err)
                out.append(x)
            return out
        if not isinstance(value, (list, tuple)) or not all(isinstance(s, str) for s in value):
            raise ValueError(f"expected a list of strings, got {value!r}")
        strs: list[str] = [s for s in value if s.strip()]
        if self.choices is not None:
            bad = [s for s in strs if s not in self.choices]
            if bad:
                raise ValueError(f"entries must be among {', '.join(self.choices)}; got {bad}")
        return strs

    @property
    def interval(self) -> str:
        """``(0, 60]``-style range ('' without bounds)."""
        return interval_text(self.lo, self.hi, self.lo_open, self.hi_open)

    def descriptor(self) -> Any:
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        text = []
        if self.interval:
            text.append(f"range {self.interval}" + (f": {self.why}" if self.why else ""))
        if self.choices:
            text.append("one of " + ", ".join(self.choices))
        if self.length is not None:
            text.append(f"{self.length} values")
        if self.runtime is None:
            text.append("fixed after start-up")
        unit = self.unit_text
        read_only = self.runtime is None if self.read_only is None else self.read_only
        d = ParameterDescriptor(name=self.name,
                                description=(f"[{unit}] " if unit is not None else "") + self.description,
                                additional_constraints="; ".join(text), read_only=read_only)
        # ROS checks these itself (before the on-set callback); an open side is +/-inf, an
        # exclusive bound is enforced by check() (ROS ranges are inclusive)
        if self.kind == "float" and (self.lo is not None or self.hi is not None):
            d.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if self.lo is None else float(self.lo),
                to_value=math.inf if self.hi is None else float(self.hi))]
        if self.kind == "int" and (self.lo is not None or self.hi is not None):
            big = 2**63 - 1
            d.integer_range = [IntegerRange(from_value=-big if self.lo is None else math.ceil(self.lo),
                                            to_value=big if self.hi is None else math.floor(self.hi))]
        return d


def declare_params(node: Any, specs: Iterable[Spec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` (values from the node's overrides, e.g.
    ``--ros-args -p name:=value``, else the defaults), validated; returns
    ``{name: value}``. A bad value raises :class:`ParamError` naming the
    parameter (one line). Then installs the on-set callback: a change of a
    parameter with a ``runtime`` method is validated and applied by it (or
    refused with its reason), any other change is refused."""
    specs = list(specs)
    overrides = getattr(node, "_parameter_overrides", {})
    values = {}
    where = f"node {node.get_fully_qualified_name()}"
    for s in specs:
        raw = overrides[s.name].value if s.name in overrides else s.default
        try:
            v = s.check(raw)
        except ValueError as exc:
            raise ParamError(where, f"parameter {s.name}", str(exc)) from None
        stored = v if s.kind != "str[]" else (list(v) or [""])   # rclpy cannot infer the type of []
        node.declare_parameter(s.name, stored, s.descriptor(), ignore_override=True)
        values[s.name] = v
    by_name = {s.name: s for s in specs}

    def refuse(reason: str) -> Any:
        from rcl_interfaces.msg import SetParametersResult
        hook = getattr(node, "on_parameter_refused", None)
        if hook is not None:
            hook(reason)
        return SetParametersResult(successful=False, reason=reason)

    def on_set(params: list[Any]) -> Any:
        from rcl_interfaces.msg import SetParametersResult
        staged = []
        for p in params:
            s = by_name.get(p.name)
            if s is None:
                continue                      # not ours (use_sim_time, ...)
            try:
                v = s.check(p.value)
            except ValueError as exc:
                return refuse(f"{p.name}: {exc}")
            if s.runtime is None:
                if v == values[s.name]:
                    continue
                return refuse(f"{p.name} is fixed after start-up (restart the node to change it)")
            staged.append((s, v))
        for s, v in staged:
            assert s.runtime is not None          # fixed ones were refused above
            try:
                (s.runtime if callable(s.runtime) else getattr(node, s.runtime))(v)
            except ValueError as exc:
                return refuse(f"{s.name}: {exc}")
            values[s.name] = v
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def file_leaves(params: Params) -> list[tuple[str, Any]]:
    """(dotted path, value) of every leaf of a parameter file that a ROS
    parameter can hold: numbers, booleans, strings, non-empty lists of one of
    them. Empty lists, nulls and nested lists stay file-only (``overrides``)."""
    out: list[tuple[str, Any]] = []

    def walk(d: dict[str, Any], prefix: str) -> None:
        for k, v in d.items():
            path = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(v, path + ".")
            elif isinstance(v, (bool, int, float, str)):
                out.append((path, v))
            elif isinstance(v, list) and v and all(isinstance(x, (bool, int, float, str)) for x in v):
                kinds = {bool if isinstance(x, bool) else (str if isinstance(x, str) else float) for x in v}
                if len(kinds) == 1:
                    out.append((path, list(v)))
    walk(params.to_dict(), "")
    return out


def load_node_params(node: Any, default_file: str, runtime: dict[str, Callable[..., Any]] | None = None,
                     exclude: Iterable[str] = (), limits: dict[str, tuple[Any, Any]] | None = None) -> Params:
    """Declare ``params_file`` and ``overrides`` on ``node``, load the file,
    then declare every leaf of it (:func:`file_leaves`) as a ROS parameter
    named by its YAML path (``pid.kp``, ``limits.displacement``): its value
    in the file (after ``overrides``) is the default, ``--ros-args -p
    name:=value`` and ``--params-file FILE`` (``<node>: ros__parameters:``
    nested as in the package YAML) override it, and the returned Params hold
    the result, so the node reads every value as before. The descriptor
    says the unit, the file and path and the value's comment, the type, the
    range (both from the file's ``[unit] {range: reason}`` tags,
    :mod:`agb_common.param_meta`; ``limits[path]`` = (lo, hi) replaces a
    range), the list length, and read-only unless ``runtime[path]`` is a callable
    that applies a change while the node runs (it may raise ValueError to
    refuse it; the change is validated by the type, length and limits
    first). Paths in ``exclude`` are not declared (the node declares them
    itself)."""
    v = declare_params(node, [
        Spec("params_file", default_file, "parameter file: a short name (config/<name>.yaml) or a path"),
        Spec("overrides", [""], "KEY=VALUE overrides of the parameter file")])
    params = load(v["params_file"], v["overrides"])
    runtime, limits, skip = runtime or {}, limits or {}, set(exclude)
    source = Path(params.source)
    tags = file_meta(source) if source.is_file() else {}
    specs = []
    for path, value in file_leaves(params):
        if path in skip or path in ("params_file", "overrides"):
            continue
        m = tags.get(path)
        lo, hi, lo_open, hi_open, why = ((m.lo, m.hi, m.lo_open, m.hi_open, m.why) if m is not None
                                         else (None, None, False, False, ""))
        if path in limits:
            (lo, hi), lo_open, hi_open, why = limits[path], False, False, "set by the node"
        fn = runtime.get(path)
        text = f"{params.source}: {path}" + (f": {m.text}" if m is not None and m.text else "")
        specs.append(Spec(path, value, text, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, why=why,
                          unit=m.unit if m is not None else None, runtime=fn, read_only=fn is None,
                          length=len(value) if isinstance(value, list) else None))
    unknown = sorted(set(runtime) - {s.name for s in specs})
    if unknown:
        raise ValueError(f"runtime parameters {unknown} are not leaves of {params.source}")
    got = declare_params(node, specs)
    changed = {k: val for k, val in got.items() if val != params.get_any(k)}
    return params.with_overrides(changed) if changed else params


# ---------------------------------------------------------------------------
# main()
# ---------------------------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:400] + ("..." if len(text) > 400 else "")


def _malformed_param(args: list[str]) -> str:
    """The first ``-p NAME:=VALUE`` of the ``--ros-args`` part of ``args`` whose
    VALUE is not YAML (rcl parses it as YAML), described in one line, else ''."""
    import yaml
    ros = False
    for i, a in enumerate(args):
        if a == "--ros-args":
            ros = True
        elif a == "--":
            ros = False
        elif ros and a in ("-p", "--param") and i + 1 < len(args):
            name, sep, value = args[i + 1].partition(":=")
            if not sep:
                return f"-p {args[i + 1]!r}: expected NAME:=VALUE"
            try:
                yaml.safe_load(value)
            except yaml.YAMLError as exc:
                return f"-p {name}:={value!r}: value is not valid YAML ({_one_line(exc).split(' in ')[0]})"
    return ""


def make_executor(context: Any) -> Any:
    """The events executor (about 10x faster round trips than the
    single-threaded one here, ROS_ENV.md) unless ``AGB_EXECUTOR=single``."""
    import os
    if os.environ.get("AGB_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor(context=context)


def run_node(factory: Callable[[], Any], args: list[str] | None = None,
             user_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Create the node from ``factory()`` after ``rclpy.init`` and spin it.

    Returns 0 on a normal stop (Ctrl-C, SIGTERM, or ``node.done`` set), 2
    with a one-line message when a parameter (or the file, or the command
    line) is bad, or the factory raises one of ``user_errors``.
    """
    from rclpy._rclpy_pybind11 import RCLError
    args = args if args is not None else sys.argv
    bad = _malformed_param(args)
    if bad:                                 # rcl would log its own error line before ours
        print(f"error: bad ROS command line: {bad}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args)
    except RCLError as exc:                 # e.g. -p name:=<malformed YAML>
        print(f"error: bad ROS command line: {_one_line(exc)}", file=sys.stderr)
        return 2
    bad_input: tuple[type[BaseException], ...] = (ParamError, *user_errors)
    node = None
    try:
        try:
            node = factory()
        except bad_input as exc:
            print(f"error: {_one_line(exc)}", file=sys.stderr)
            return 2
        except RCLError as exc:
            print(f"error: {_one_line(exc)}", file=sys.stderr)
            return 2
        executor = make_executor(None)
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, "done", False):
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if rclpy.ok():
                    raise
                # SIGINT/SIGTERM shut the context down while a callback was
                # publishing: that is the normal way to stop
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

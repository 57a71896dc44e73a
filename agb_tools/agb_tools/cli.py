"""The ``agb`` command line.

Each subcommand lives in ``agb_tools/commands/<name>.py`` and exposes
``register(subparsers, common)``, where ``common`` is a parent parser carrying
the options every subcommand shares:

* ``--json``       print a machine-readable JSON document instead of text,
* ``--set K=V``    override any parameter (repeatable), e.g. ``--set bearing.clearance=25e-6``,
* ``--out DIR``    folder for figures and other outputs (default ``out/``).

A handler takes the parsed ``args`` and returns a :class:`Result`; this module
prints it as text or JSON and turns :class:`~agb_common.params.ParamError`
and other user errors into a one-line message and exit status 2.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import os
import pkgutil
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agb_common.params import ParamError
from agb_common.results import ResultMapping

#: the ``sub`` argument of each command module's ``register(sub, common)``
if TYPE_CHECKING:
    SubParsers = argparse._SubParsersAction[argparse.ArgumentParser]
else:
    SubParsers = argparse._SubParsersAction

__all__ = ["Result", "UserError", "main", "build_parser"]


class UserError(Exception):
    """An error caused by the user's input: printed without a traceback."""


@dataclass
class Result:
    """What a subcommand returns: data for ``--json``, text for people."""
    data: dict[str, Any]
    text: str = ""
    figures: list[str] = field(default_factory=list)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, ResultMapping):           # typed results (agb_common.results)
        return _jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, complex):
        return {"re": obj.real, "im": obj.imag}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--json", action="store_true", help="print JSON instead of text")
    common.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a parameter (repeatable)")
    common.add_argument("--out", type=Path, default=Path("out"),
                        help="folder for figures and outputs (default: out/)")
    parser = argparse.ArgumentParser(
        prog="agb", description="Active gas bearing rotor: simulation, control, "
        "identification and run-ups over ROS 2.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    from agb_tools import commands
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"agb_tools.commands.{mod.name}")
        module.register(sub, common)
    return parser


def _select_calibration(args: argparse.Namespace) -> None:
    """``--set calibration=NAME`` selects the calibration set of every parameter
    file (config/calibration.yaml) for this command; it is not a file key."""
    import os

    from agb_plant_sim.calibration import CALIBRATION_ENV, active_calibration
    rest = []
    for ov in getattr(args, "overrides", []) or []:
        key, _, val = ov.partition("=")
        if key.strip() == "calibration":
            os.environ[CALIBRATION_ENV] = val.strip()
            active_calibration()                 # unknown name: one-line error
        else:
            rest.append(ov)
    if hasattr(args, "overrides"):
        args.overrides = rest


@contextlib.contextmanager
def _stdout_kept_for_json(active: bool) -> Iterator[None]:
    """With ``--json`` stdout carries the JSON document alone: while the command
    runs, file descriptor 1 points at stderr, so what libraries write there
    directly (Fast DDS' log, e.g. its shared-memory transport errors) goes to
    stderr instead of into the document."""
    try:
        saved = os.dup(1) if active else None
    except OSError:                      # no stdout at all: nothing to keep clean
        saved = None
    if saved is None:
        yield
        return
    sys.stdout.flush()
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _select_calibration(args)
        with _stdout_kept_for_json(bool(getattr(args, "json", False))):
            result = args.func(args)
    except (ParamError, UserError) as exc:
        print(f"agb: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("agb: interrupted", file=sys.stderr)
        return 130
    try:
        if getattr(args, "json", False):
            doc = dict(result.data)
            if result.figures:
                doc["figures"] = result.figures
            print(json.dumps(_jsonable(doc), indent=2))
        else:
            if result.text:
                print(result.text.rstrip())
            for fig in result.figures:
                print(f"figure: {fig}")
        sys.stdout.flush()
    except BrokenPipeError:          # `agb ... | head`: the reader left, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":  # pragma: no cover
    # `python -m agb_tools.cli`: run the imported module's main, so that the
    # exception classes the subcommands raise are the ones caught above
    from agb_tools.cli import main as _main
    sys.exit(_main())

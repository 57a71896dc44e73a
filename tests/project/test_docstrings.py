"""NumPy-style docstrings with units on the documented public API (issue 13).

For every public function and public method of a public class in
``DOCUMENTED`` (the modules brought to the standard; add a module here once
its docstrings are written): a docstring whose summary line ends in a full
stop, a ``Parameters`` section naming every argument as ``name : type``, a
``Returns`` (or ``Yields``) section when the function returns something, and
a unit in brackets (``[m]``, ``[rad/s]``, ``[-]`` for dimensionless) in the
description of every numeric argument (annotated ``float``, ``ArrayLike`` or
an array). The count is printed with the suite's output.
"""
from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from typing import Any

import pytest

DOCUMENTED = (
    "agb_common.params", "agb_common.discretize", "agb_common.results",
    "agb_plant_sim.calibration", "agb_plant_sim.plant_model",
    "agb_plant_sim.rotor.unbalance", "agb_plant_sim.rotor.bearing_support",
    "agb_plant_sim.bearing.equilibrium",
    "agb_controller.interface",
    "agb_identification.experiment",
    "agb_tools.plotting",
    "agb_plant_sim.bearing.config", "agb_plant_sim.rotor.config",
)

NUMERIC = re.compile(r"\b(float|ArrayLike|ndarray|NDArray)\b")
PROPERTIES: set[Any] = set()       # getters: a summary line, no Returns section
SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}$", re.M)


def _public(mod: Any) -> Iterator[tuple[str, Callable[..., Any]]]:
    names = getattr(mod, "__all__", None) or [n for n in vars(mod) if not n.startswith("_")]
    for name in names:
        obj = getattr(mod, name)
        if getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{mod.__name__}.{name}", obj
        elif inspect.isclass(obj):
            for mname, m in vars(obj).items():
                if mname.startswith("_"):
                    continue
                if isinstance(m, property):
                    PROPERTIES.add(m.fget)
                f = m.fget if isinstance(m, property) else getattr(m, "__func__", m)
                if inspect.isfunction(f):
                    yield f"{mod.__name__}.{name}.{mname}", f


def _sections(doc: str) -> dict[str, str]:
    parts = SECTION.split(doc)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def problems(qualname: str, f: Callable[..., Any]) -> list[str]:
    doc = inspect.getdoc(f)
    if not doc:
        return [f"{qualname}: no docstring"]
    out = []
    if not doc.splitlines()[0].rstrip().endswith("."):
        out.append(f"{qualname}: summary line does not end in a full stop")
    sig = inspect.signature(f)
    params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")
              and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    sec = _sections(doc)
    if params:
        text = sec.get("Parameters")
        if text is None:
            return out + [f"{qualname}: no Parameters section"]
        for p in params:
            m = re.search(rf"^(?:\w+, )*{re.escape(p.name)}(?:, \w+)* : (.+)$((?:\n(?!\S).*)*)", text, re.M)
            if m is None:
                out.append(f"{qualname}: parameter {p.name!r} not documented as `{p.name} : type`")
                continue
            ann = str(p.annotation) if p.annotation is not p.empty else m[1]
            if NUMERIC.search(ann) and not re.search(r"\[[^\]]+\]", m[1] + m[2]):
                out.append(f"{qualname}: numeric parameter {p.name!r} gives no unit in brackets")
    ret = sig.return_annotation
    returns_something = ret is not sig.empty and str(ret) not in ("None", "NoReturn")
    if returns_something and not ({"Returns", "Yields"} & set(sec)) and f not in PROPERTIES:
        out.append(f"{qualname}: no Returns section")
    return out


def _collect() -> list[tuple[str, Callable[..., Any]]]:
    return [item for m in DOCUMENTED for item in _public(importlib.import_module(m))]


def test_documented_api_has_numpy_docstrings_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    items = _collect()
    bad = [p for q, f in items for p in problems(q, f)]
    assert not bad, f"{len(bad)} docstring problems:\n" + "\n".join(bad)
    n_params = sum(len([p for p in inspect.signature(f).parameters if p not in ("self", "cls")]) for _, f in items)
    with capsys.disabled():
        print(f"\n    docstrings: {len(items)} public functions/methods in {len(DOCUMENTED)} modules, "
              f"{n_params} parameters, all NumPy style with units")


def test_the_checker_finds_what_it_should() -> None:
    def no_units(x: float) -> float:
        """Twice x.

        Parameters
        ----------
        x : float
            A length.

        Returns
        -------
        float
            Twice x [m].
        """
        return 2 * x

    def undocumented(a: int) -> int:
        """Something."""
        return a

    assert problems("no_units", no_units) == ["no_units: numeric parameter 'x' gives no unit in brackets"]
    assert problems("undocumented", undocumented) == ["undocumented: no Parameters section"]

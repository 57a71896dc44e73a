"""Lint and type checks, run by the test command (and so by CI): ``ruff check``
and ``mypy`` with the configuration in ``pyproject.toml`` ([tool.ruff],
[tool.mypy]; the strict tier and the remaining exceptions are listed there with
their reasons). Each prints its closing line, so the suite's output shows them
clean. mypy keeps its cache in ``.build/mypy_cache`` (a cold run takes ~20 s,
a warm one ~2 s)."""
from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _run(tool: str, *args: str) -> subprocess.CompletedProcess[str]:
    exe = BIN / tool
    if not exe.exists():
        pytest.fail(f"{tool} is not installed in {BIN} (it is in the `test` extra: bash scripts/setup.sh)")
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run([str(exe), *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def _report(capsys: pytest.CaptureFixture[str], line: str) -> None:
    with capsys.disabled():
        print(f"\n    {line}")


def test_ruff_clean(capsys: pytest.CaptureFixture[str]) -> None:
    r = _run("ruff", "check", "--no-cache", ".")
    assert r.returncode == 0, f"ruff check:\n{r.stdout}{r.stderr}"
    _report(capsys, f"ruff check: {r.stdout.strip().splitlines()[-1]}")


def test_mypy_clean(capsys: pytest.CaptureFixture[str]) -> None:
    r = _run("mypy", "--cache-dir", str(ROOT / ".build" / "mypy_cache"))
    assert r.returncode == 0, f"mypy:\n{r.stdout}{r.stderr}"
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]["overrides"]
    strict = sum(len(o["module"]) for o in cfg if o.get("disallow_untyped_defs"))
    lax = sum(len(o["module"]) for o in cfg if o.get("ignore_errors"))
    _report(capsys, f"mypy: {r.stdout.strip().splitlines()[-1]} (strict flag set on {strict} modules, "
                    f"{lax} listed exceptions)")


def test_matplotlib_backend_is_chosen_in_one_place() -> None:
    hits = sorted(str(p.relative_to(ROOT)) for d in ("agb_plant_sim", "agb_controller", "agb_identification",
                                                     "agb_tools", "bench")
                  for p in (ROOT / d).rglob("*.py") if 'matplotlib.use(' in p.read_text())
    assert hits == ["agb_tools/agb_tools/plotting.py"], hits


def test_every_package_is_marked_typed() -> None:
    """PEP 561: ``py.typed`` in every package, in the checkout and installed."""
    import importlib

    for pkg in ("agb_plant_sim", "agb_controller", "agb_identification", "agb_tools"):
        assert (ROOT / pkg / pkg / "py.typed").is_file(), pkg
        assert (Path(importlib.import_module(pkg).__file__).parent / "py.typed").is_file(), f"{pkg}: not installed"

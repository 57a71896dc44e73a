"""The README's conventions agree with the code: the film-thickness formula
(sign of each term checked against the Reynolds solver's film) and the units
of the bag-interface table against the message definitions' comments."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()

pytestmark = pytest.mark.verification

SIGN = {"+": 1.0, "−": -1.0, "-": -1.0}


def test_film_thickness_formula_matches_the_solver() -> None:
    m = re.search(r"h = h0 ([+−-]) eX cos θ ([+−-]) eY sin θ", README)
    assert m, "README: film-thickness formula not found"
    sx, sy = SIGN[m[1]], SIGN[m[2]]
    from agb_plant_sim.bearing import GasBearing
    gb = GasBearing(overrides=["grid.n_theta=32", "grid.n_z=8"])
    ex, ey = 0.3 * gb.h0, -0.2 * gb.h0
    Hc = gb.solver.film(ex, ey)[3]                      # cells, scaled by h0
    th = np.tile(gb.grid.tc, gb.grid.nz)
    np.testing.assert_allclose(Hc * gb.h0, gb.h0 + sx * ex * np.cos(th) + sy * ey * np.sin(th),
                               rtol=0, atol=1e-12 * gb.h0)
    # X positive down, theta from X: a journal displaced down thins the bottom film
    bottom = int(np.argmin(np.abs(np.angle(np.exp(1j * gb.grid.tc)))))
    assert gb.solver.film(0.5 * gb.h0, 0.0)[3][bottom] < 1.0


def _msg_units(msg: str) -> dict[str, str]:
    units = {}
    for line in (ROOT / "agb_msgs" / "msg" / f"{msg}.msg").read_text().splitlines():
        f = re.match(r"\s*[\w/]+\s+(\w+)\s*#(.*)", line)
        if f:
            found = re.findall(r"\[([^\[\]]+)\]", f[2])
            if found:
                units[f[1]] = found[-1]
    return units


def test_bag_table_units_match_the_messages() -> None:
    rows = re.findall(r"^\| `\w+` \| `agb_msgs/msg/(\w+)` \| ([^|]+) \|", README, re.M)
    assert len(rows) >= 3, "README: bag interface table not found"
    checked = 0
    for msg, fields in rows:
        units = _msg_units(msg)
        for names, unit in re.findall(r"((?:`\w+(?:\.\w+)?`(?:, )?)+) \[([^\]]+)\]", fields):
            # "`step`, `x`, `y` [m]": the unit is that of the fields the .msg gives one
            # (the last name before the bracket always has one)
            listed = re.findall(r"`(\w+)`", names)
            assert listed[-1] in units, f"README gives {msg}.{listed[-1]} [{unit}], the .msg no unit"
            for name in (n for n in listed if n in units):
                assert units[name] == unit, f"README says {msg}.{name} [{unit}], the .msg says [{units[name]}]"
                checked += 1
    assert checked >= 5

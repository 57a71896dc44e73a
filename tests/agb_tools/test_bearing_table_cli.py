"""Coefficient-table cache and the ``agb bearing`` subcommands (smoke level)."""
from __future__ import annotations

import json

import numpy as np

from agb_common.params import load
from agb_plant_sim.bearing import GasBearing, rpm_to_rad
from agb_plant_sim.bearing.table import coefficient_table

COARSE = ["grid.n_theta=48", "grid.n_z=12"]


def test_table_cached_and_keyed_by_parameters(tmp_path, monkeypatch):
    monkeypatch.setenv("AGB_CACHE_DIR", str(tmp_path))
    p = load("bearing", COARSE)
    calls = []
    t1 = coefficient_table(p, speeds_rpm=[0, 6000], progress=lambda i, n, lab: calls.append(i))
    assert not t1.from_cache and calls == [1, 2] and t1.path.is_file()
    t2 = coefficient_table(p, speeds_rpm=[0, 6000], progress=False)
    assert t2.from_cache and t2.key == t1.key
    np.testing.assert_array_equal(t1.K, t2.K)
    # any parameter change gives a new key
    t3 = coefficient_table(p.with_overrides(["bearing.clearance=24e-6"]), speeds_rpm=[0, 6000], progress=False)
    assert t3.key != t1.key and not t3.from_cache
    # table entries equal a direct equilibrium + coefficients computation
    gb = GasBearing(p)
    q = gb.equilibrium(gb.weight_share, 0.0, rpm_to_rad(6000))
    c = gb.coefficients(q.eX, q.eY, rpm_to_rad(6000))
    np.testing.assert_allclose(t1.K[0, 0, 0, 1], c.K, rtol=1e-6)
    np.testing.assert_allclose(t1.B[0, 0, 0, 1], c.B, rtol=1e-6)
    K, D, B = t1.at(3000)
    np.testing.assert_allclose(K, 0.5 * (t1.K[0, 0, 0, 0] + t1.K[0, 0, 0, 1]))


def test_table_layouts_and_self_acting(tmp_path, monkeypatch):
    monkeypatch.setenv("AGB_CACHE_DIR", str(tmp_path))
    p = load("bearing", COARSE)
    t = coefficient_table(p, speeds_rpm=[0, 8000], layouts=["four", "bottom"], progress=False)
    assert t.ok.all()
    # self-acting bearing: no equilibrium at rest (NaN, ok False), one at speed
    ts = coefficient_table(p.with_overrides(["injection.enabled=false"]), speeds_rpm=[0, 10000], progress=False)
    assert not ts.ok[0, 0, 0, 0] and ts.ok[0, 0, 0, 1]


def test_cli_bearing_commands(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("AGB_CACHE_DIR", str(tmp_path / "cache"))
    from agb_tools.cli import main
    out = str(tmp_path / "out")
    assert main(["bearing", "static", "--ex", "5e-6", "--rpm", "10000", "--json", "--out", out,
                 "--set", "grid.n_theta=48", "--set", "grid.n_z=12"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["FX"] < 0 and doc["figures"][0].endswith(".png")
    assert abs(doc["injected_total_kg_s"] - doc["edge_outflow_kg_s"]) < 1e-6 * doc["edge_outflow_kg_s"]
    assert main(["bearing", "coefficients", "--equilibrium", "--rpm", "4000", "--no-png", "--out", out,
                 "--set", "grid.n_theta=48", "--set", "grid.n_z=12"]) == 0
    assert "B* [N/V]" in capsys.readouterr().out
    assert main(["bearing", "table", "--speeds", "0,5000", "--json", "--no-png", "--out", out,
                 "--set", "grid.n_theta=48", "--set", "grid.n_z=12"]) == 0
    assert len(json.loads(capsys.readouterr().out)["speeds_rpm"]) == 2
    assert main(["bearing", "cd", "--json", "--out", out]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["figures"][0].endswith("bearing_cd.png") and len(doc["cd"]) == 3
    assert main(["bearing", "equilibrium", "--pressures", "4e5,8e5", "--speeds", "0,3000", "--json", "--out", out,
                 "--set", "grid.n_theta=48", "--set", "grid.n_z=12"]) == 0
    pts = json.loads(capsys.readouterr().out)["points"]
    assert len(pts) == 4 and pts[2]["eX"] < pts[0]["eX"]     # 8 bar sits higher (smaller eX) than 4 bar
    assert main(["bearing", "static", "--ex", "40e-6", "--no-png"]) == 2          # beyond the 25 um clearance
    assert main(["bearing", "static", "--set", "bearing.nope=1"]) == 2            # unknown parameter

"""Typed configs (issue 13): the parameter files are read into frozen dataclasses
at the boundary (``BearingConfig``, ``RigConfig``, ``PlantConfig``; the valve's
``ValveParams`` and the identification's ``IdentificationConfig`` already were),
and the physics classes take the typed values. Built from the config or from the
file, the model is the same; a bad value gives the same one-line error."""
from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap

import numpy as np
import pytest

from agb_common.params import ParamError, load
from agb_plant_sim.bearing import BearingConfig, GasBearing
from agb_plant_sim.plant import PlantConfig
from agb_plant_sim.rotor.config import RigConfig
from agb_plant_sim.rotor.rig import build_rig

COARSE = {"grid.n_theta": 32, "grid.n_z": 8}
#: Params' reading methods: a physics class that calls one still parses the file itself
READS = {"float", "int", "str", "bool", "floats", "strings", "section", "get_any"}


def _reads(fn) -> list[str]:
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    return [f"{n.func.attr} (line {n.lineno})" for n in ast.walk(tree)
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr in READS]


def test_physics_constructors_read_no_parameter_keys() -> None:
    assert _reads(GasBearing.__init__) == []
    assert _reads(build_rig) == []


def test_gas_bearing_from_config_equals_from_file() -> None:
    p = load("agb_plant_sim:bearing", COARSE)
    cfg = BearingConfig.from_params(p)
    a, b = GasBearing(p), GasBearing(cfg)
    assert a.config == cfg and b.params is None
    for k in ("D", "L", "h0", "mu", "pa", "rt", "r0", "l0", "bias", "weight_share", "tol", "maxit", "max_omega"):
        assert getattr(a, k) == getattr(b, k), k
    assert np.array_equal(a.S, b.S) and np.array_equal(a.ps_abs, b.ps_abs) and a.open_idx == b.open_idx
    sa, sb = a.static(2e-6, 1e-6, 500.0), b.static(2e-6, 1e-6, 500.0)
    assert np.array_equal(sa.force, sb.force)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.clearance = 1.0                                     # type: ignore[misc]
    with pytest.raises(TypeError, match="overrides"):
        GasBearing(cfg, overrides={"bearing.clearance": 3e-5})
    with pytest.raises(TypeError, match="BearingConfig"):
        b.with_overrides({"bearing.clearance": 3e-5})
    c = GasBearing(dataclasses.replace(cfg, clearance=30e-6))   # a typed change without the file
    assert c.h0 == 30e-6 and c.solver.h0 == 30e-6


def test_bearing_config_keeps_the_one_line_errors() -> None:
    with pytest.raises(ParamError, match=r"bearing\.yaml: injection\.pin_diameter: must be smaller"):
        BearingConfig.from_params(load("agb_plant_sim:bearing", {"injection.profile": "annular",
                                                                 "injection.pin_diameter": 3e-3}))
    with pytest.raises(ParamError, match=r"grid\.half: mid-plane symmetry"):
        GasBearing(overrides={"injection.axial_position": 0.3})
    closed = BearingConfig.from_params(load("agb_plant_sim:bearing", {"injection.injectors.top.open": False}))
    assert [j.name for j in closed.injectors] == ["bottom", "left", "right"]


def test_rig_from_config_equals_from_file() -> None:
    p = load("agb_plant_sim:rotor")
    cfg = RigConfig.from_params(p)
    a, b = build_rig(p), build_rig(cfg)
    assert np.array_equal(a.M, b.M) and np.array_equal(a.K_shaft, b.K_shaft)
    assert np.array_equal(a.state_matrix(500.0, None, None), b.state_matrix(500.0, None, None))
    assert a.meta["params_digest"] == b.meta["params_digest"] == p.digest()
    assert (cfg.support is not None) == bool(a.supports)
    assert list(cfg.elements) == ["L", "od", "E", "G", "rho", "nu", "name"]   # the old dict's keys
    with pytest.raises(ParamError, match=r"rotor\.yaml: disc\.node: must lie in \[0, 17\]"):
        RigConfig.from_params(load("agb_plant_sim:rotor", {"disc.node": 99}))


def test_plant_config_is_what_the_simulation_uses() -> None:
    from agb_plant_sim.plant import PlantSimulation

    sim = PlantSimulation(overrides={"model": "equivalent_2dof", "unbalance.me": 3e-6})
    c = sim.config
    assert c == PlantConfig.from_params(sim.params)
    assert (c.model, c.unbalance_me, c.dt) == ("equivalent_2dof", 3e-6, sim.dt)
    assert (sim.limit, sim.max_acc, sim.noise) == (c.displacement_limit, c.max_acceleration, c.noise_rms)

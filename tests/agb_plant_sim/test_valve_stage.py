"""The valve stage outside the plant (what valve_node runs) against the same
stage inside it: the plant model takes the four effective injector voltages,
so stepping the valves elsewhere and handing over u_eff gives the very same
trajectory (bitwise: the same operations on the same numbers)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.piezo_valve import FourValves, IdealValves, build_valves
from agb_plant_sim.plant import PlantSimulation, valve_params


def _command(k):
    return 0.8 * math.sin(2 * math.pi * 130 * k * 2e-4), 0.5 * math.cos(2 * math.pi * 60 * k * 2e-4)


@pytest.mark.parametrize("overrides", [["model=equivalent_2dof"], ["model=fe_linear"],
                                       ["model=fe_linear", "fe_linear.valves=false"]])
def test_external_valve_stage_gives_the_same_trajectory(overrides):
    p = load("plant", overrides)
    inside, outside = PlantSimulation(p), PlantSimulation(p)
    valves = build_valves(valve_params(p))        # what the run's valve node is given
    for sim in (inside, outside):
        sim.set_speed(700.0, 2000.0)
    for k in range(600):
        u = _command(k)
        a = inside.step(u)
        b = outside.step_effective(valves.step(*u).u_eff)
        assert a == b
    assert np.array_equal(inside.u_eff, outside.u_eff)


def test_valve_params_follow_the_plant_model():
    assert isinstance(build_valves(valve_params(load("plant", ["model=fe_linear"]))), FourValves)
    assert isinstance(build_valves(valve_params(load("plant", ["model=fe_linear", "fe_linear.valves=false"]))),
                      IdealValves)
    assert isinstance(build_valves(valve_params(load("plant", ["model=equivalent_2dof"]))), IdealValves)
    vp = valve_params(load("plant", ["fe_linear.valve_overrides=['pd.enabled=false']"]))
    assert vp.bool("pd.enabled") is False


def test_ideal_valves_pass_the_clamped_command():
    v = IdealValves()
    s = v.step(1.5, -7.0)
    assert s.u_eff.tolist() == [6.5, 3.5, 0.0, 10.0]
    assert s.saturated.tolist() == [False, False, True, True]
    s = v.step(math.nan, 0.0)                     # rejected: the last valid command held
    assert s.rejected and s.u_eff.tolist() == [6.5, 3.5, 0.0, 10.0] and v.rejected_commands == 1

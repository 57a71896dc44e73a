"""Hysteresis visible in the bag (issue 15): the staircase test of thesis
Fig. 2.9 through the node graph (stand-in controller -> valve_command ->
valve_node -> valve_state -> stand-in plant, recorded by recorder_node), open
loop and with the local PD loop, read back from the bags alone.

References: sec. 2.2.4.2 "equilibrium position can change approx. 15 % due to
the hysteresis" (issue 5's band 15 +/- 2 % of travel, as
tests/agb_plant_sim/test_piezo_valve.py), and the PD loop removing it (under 2 %, issue 5).
Verification: the recorded extensions equal the valve core (FourValves) fed
the same commands in this process, exactly (the node adds transport only)."""
from __future__ import annotations

import os

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.piezo_valve import FourValves, hysteresis_width
from agb_tools.valve_staircase import run_staircase, staircase_from_bag

pytestmark = pytest.mark.ros

STEP_V, DWELL = 1.0, 0.02        # 1 V stairs (Fig. 2.9); 20 ms = 100 samples, > 4x the PD's ~5 ms settling


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    out = tmp_path_factory.mktemp("staircase")
    res = {}
    for name, closed in (("open_loop", False), ("pd", True)):
        ns = f"/stair{os.getpid()}_{name}"
        run = run_staircase(out / name, closed_loop=closed, step_v=STEP_V, dwell=DWELL, namespace=ns)
        res[name] = (run, staircase_from_bag(out / name, ns))
    return res


def _core(closed: bool, ux: np.ndarray) -> np.ndarray:
    v = FourValves.from_params(load("valve", [f"pd.enabled={'true' if closed else 'false'}"]))
    v.reset()
    return np.array([v.step(float(u), float(u)).position[0] for u in ux])


@pytest.mark.parametrize("name", ["open_loop", "pd"])
def test_every_step_recorded_and_equal_to_the_core(bags, name):
    run, got = bags[name]
    n = run["ux"].size
    assert got["step"].tolist() == list(range(n)) and got["n_commands"] == n
    np.testing.assert_array_equal(got["command_v"], run["ux"] + run["bias"])
    assert np.array_equal(got["position"], _core(name == "pd", run["ux"]))


def test_open_loop_hysteresis_in_the_bag(bags):
    run, got = bags["open_loop"]
    np.testing.assert_array_equal(got["levels"], run["levels"])
    w = hysteresis_width(got["levels"], got["settled"], run["travel"])
    assert abs(w - 0.15) <= 0.02                      # thesis "approx. 15 %", issue 5's band
    m = (got["levels"].size + 1) // 2
    up, down = got["settled"][:m], got["settled"][m - 1:][::-1]
    assert np.all(down - up >= -1e-12) and np.max(down - up) > 0.1 * run["travel"]   # counter-clockwise loop


def test_pd_loop_removes_the_hysteresis_in_the_bag(bags):
    run, got = bags["pd"]
    w = hysteresis_width(got["levels"], got["settled"], run["travel"])
    assert w < 0.02                                    # issue 5: under 2 %
    ideal = got["levels"] * run["travel"] / run["u_max"]
    assert np.max(np.abs(got["settled"] - ideal)) < 0.02 * run["travel"]


def test_staircase_figure(bags, tmp_path):
    from agb_tools.valve_staircase import plot_staircases
    (ro, ol), (rc, cl) = bags["open_loop"], bags["pd"]
    w_ol = hysteresis_width(ol["levels"], ol["settled"], ro["travel"])
    w_cl = hysteresis_width(cl["levels"], cl["settled"], rc["travel"])
    p = plot_staircases(tmp_path / "valve_hysteresis_bag.png", ol, cl, w_ol, w_cl, ro["travel"])
    assert p.stat().st_size > 10_000

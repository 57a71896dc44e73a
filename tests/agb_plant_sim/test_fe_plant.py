"""The time-domain FE plant (fe_plant.py) against the frequency-domain rotor
analyses it is built from: same matrices, two independent solution paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.plant import PlantSimulation
from agb_plant_sim.rotor import unbalance_response
from agb_plant_sim.rotor.rig import with_gas_bearing


@pytest.fixture(scope="module")
def sim_factory():
    def make(*ov):
        return PlantSimulation(load("plant", ["model=fe_linear", *ov]))
    return make


def _steady_amplitude(sim, rpm, seconds):
    sim.omega = sim.omega_target = rpm * math.pi / 30
    n = int(seconds / sim.dt)
    xs = np.empty((n, 2))
    for k in range(n):
        m = sim.step([0.0, 0.0])
        xs[k] = m["x"], m["y"]
    tail = xs[-int(0.1 / sim.dt):]           # last 0.1 s: several whole periods
    return 0.5 * (tail.max(0) - tail.min(0))


@pytest.mark.parametrize("rpm", [3000.0, 9000.0])
def test_unbalance_steady_state_matches_frequency_domain(sim_factory, rpm):
    """At a grid speed the ZOH model is exact: the settled orbit equals the
    complex-amplitude solution (K - Ω²M + iΩC) Q = F of rotor/unbalance.py."""
    sim = sim_factory("fe_linear.valves=false")
    p = sim.plant
    i = int(np.argmin(abs(p.speeds_rpm - rpm)))
    assert p.speeds_rpm[i] == rpm
    amp = _steady_amplitude(sim, rpm, seconds=2.0)     # > 10 decay times of the least damped mode
    ref = unbalance_response(p.model, [rpm], sim.me, p.model.meta["disc_node"], p.model.meta["sensor_node"],
                             bearings=with_gas_bearing(p.model, p.K[i], p.D[i]))
    # sampled peak-to-peak of a sinusoid at >= 60 samples per period is within
    # 0.2 % of the amplitude; the residual transient (e^-10) is negligible
    assert amp[0] == pytest.approx(ref["amp_x"][0], rel=5e-3)
    assert amp[1] == pytest.approx(ref["amp_y"][0], rel=5e-3)


def test_speed_blend_between_grid_points_is_close(sim_factory):
    """Between grid points the blended model stays within 2 % of the exact
    response with interpolated bearing coefficients (grid of 500 rpm)."""
    sim = sim_factory("fe_linear.valves=false")
    p = sim.plant
    rpm = 5250.0
    amp = _steady_amplitude(sim, rpm, seconds=2.0)
    K = 0.5 * (p.K[10] + p.K[11])
    D = 0.5 * (p.D[10] + p.D[11])
    ref = unbalance_response(p.model, [rpm], sim.me, p.model.meta["disc_node"], p.model.meta["sensor_node"],
                             bearings=with_gas_bearing(p.model, K, D))
    assert amp[0] == pytest.approx(ref["amp_x"][0], rel=0.02)


def test_actuator_force_is_b_star_times_voltage(sim_factory):
    """Ideal valves: a differential ux gives the film force B* ux (B* the MRE
    bearing's dF/du of the vertical pair); with the piezo valves and their PD
    loop the same force is reached once the stacks settle."""
    sim = sim_factory("fe_linear.valves=false")
    ideal = sim.plant
    f = ideal.actuator_force(sim.valves.step(1.0, 0.0).u_eff, omega=0.0)
    bx = ideal.B_inj[0] @ np.array([1.0, -1.0, 0.0, 0.0])
    assert f == pytest.approx(bx, rel=1e-12)
    assert f[0] > 0                       # ux > 0 pushes the journal toward +X (J3's sign)
    sim = sim_factory()
    real = sim.plant
    for _ in range(200):                  # 40 ms >> the local loop's ~1 ms time constant
        f2 = real.actuator_force(sim.valves.step(1.0, 0.0).u_eff, omega=0.0)
    # the local PD leaves each stack within 0.38 % of travel (0.038 V) of its
    # command (test_piezo_valve); allow 0.05 V per stack through |B_injector|
    tol = np.abs(ideal.B_inj[0]) @ np.full(4, 0.05)
    assert np.all(np.abs(f2 - bx) <= tol)


def test_journal_reports_the_static_equilibrium(sim_factory):
    """At rest with no input the journal sits at the MRE equilibrium under the
    rotor's weight share: displaced down (+X), inside the clearance."""
    sim = sim_factory()
    b = sim.bearing()
    assert 0 < b["ex"] < 25e-6 and abs(b["ey"]) < 1e-9
    assert 0 < b["eccentricity_ratio"] < 1 and not b["touchdown"]

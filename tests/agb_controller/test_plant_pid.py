"""Cores of the foundation's plant and PID (no ROS): exactness of the ZOH
stepping, the unbalance response against its closed form, and the PID's
discrete laws and sign convention."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_controller.pid import PController, PIDController, build_controller
from agb_plant_sim.plant import DiscretePlant, PlantSimulation, equivalent_2dof


def test_zoh_step_is_exact_for_free_vibration():
    """x(t) of an underdamped oscillator from rest with x0: closed form."""
    m, k, c = 2.0, 1.0e6, 50.0
    A = [[0, 1], [-k / m, -c / m]]
    plant = DiscretePlant(A, [[0], [1 / m]], [[0], [1 / m]], [[1, 0]], dt=2e-4)
    plant.z = np.array([1e-5, 0.0])
    wn, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - zeta**2)
    for n in range(1, 501):
        x = plant.step([0.0], [0.0])[0]
        t = n * 2e-4
        exact = 1e-5 * math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta * wn / wd * math.sin(wd * t))
        assert x == pytest.approx(exact, abs=1e-13)   # round-off only


@pytest.mark.parametrize("rpm", [3000.0, 7000.0, 10000.0])
def test_unbalance_steady_state_matches_closed_form(rpm):
    """|X| = me Ω² / |k - mΩ² + i c Ω| once the transient has decayed."""
    p = load("plant", ["model=equivalent_2dof"])
    sim = PlantSimulation(p)
    w = rpm * 2 * math.pi / 60
    sim.omega = sim.omega_target = w
    n = int(3.0 / sim.dt)                    # 3 s >> 1/(ζ ωn) ≈ 0.07 s
    xs = np.array([sim.step([0.0, 0.0])["x"] for _ in range(n)])
    amp = 0.5 * (xs[-5000:].max() - xs[-5000:].min())
    s = p.section("equivalent_2dof")
    m, f, z = s.float("mass"), s.float("frequency_x"), s.float("damping_ratio_x")
    k, c = m * (2 * math.pi * f) ** 2, 2 * z * m * 2 * math.pi * f
    exact = p.float("unbalance.me") * w**2 / abs(k - m * w**2 + 1j * c * w)
    # sampled peak of a sinusoid at ≥ 25 samples/period: under 1 % low
    assert amp == pytest.approx(exact, rel=0.01)


def test_speed_ramp_and_bad_speed_command():
    sim = PlantSimulation(load("plant", ["model=equivalent_2dof"]))
    sim.set_speed(1000.0, 100.0)
    for _ in range(5000):                       # 1 s at 100 rad/s²
        sim.step([0.0, 0.0])
    assert sim.omega == pytest.approx(100.0, rel=1e-9)
    with pytest.raises(ValueError):
        sim.set_speed(float("nan"))
    sim.set_speed(1e9)
    assert sim.omega_target == pytest.approx(load("plant").float("speed.max_omega"))


def test_p_controller_low_pass():
    """Step response of the filtered P law reaches Kp·e with the time constant 1/(2πN)."""
    c = PController([2.0, 2.0], cutoff_hz=100.0, ts=1e-4, limit=1e9)
    out = [c.update([1.0, -1.0]) for _ in range(200)]
    tau_steps = 1 / (2 * math.pi * 100.0) / 1e-4        # 15.9 samples
    assert out[-1][0] == pytest.approx(2.0, rel=1e-5) and out[-1][1] == pytest.approx(-2.0, rel=1e-5)
    i63 = next(i for i, u in enumerate(out) if u[0] >= 2.0 * (1 - math.exp(-1)))
    assert abs(i63 + 1 - tau_steps) <= 1.5      # backward Euler: within a sample or so


def test_pid_integral_and_anti_windup():
    c = PIDController([0.0, 0.0], [100.0, 100.0], [0.0, 0.0], 1e4, ts=1e-3, limit=1.0)
    for _ in range(5):
        u = c.update([1.0, 1.0])
    assert u[0] == pytest.approx(0.5)                     # Ki Ts e n
    for _ in range(1000):
        u = c.update([1.0, 1.0])
    assert u[0] == pytest.approx(1.0)
    assert c.i[0] <= 1.0 + 1e-12                          # integral frozen at the limit, no windup
    for _ in range(15):                                   # recovers at once when e reverses
        u = c.update([-1.0, -1.0])
    assert u[0] < 0.0


def test_pid_derivative_adds_the_expected_damping():
    """With the sign convention of controller.yaml, Kd > 0 (J4) and B* > 0
    (J3) give a damping force: closed-loop ζ of the 2-DOF is ζ0 + B Kd/(2 m ωn)."""
    p = load("plant", ["equivalent_2dof.b_star=[[17.0, 0.0], [0.0, 13.0]]"])
    A, B, E, C = equivalent_2dof(p)
    m = p.float("equivalent_2dof.mass")
    kd = np.array([10.0, 20.0])
    # continuous closed loop with u = Kd·(-ẏ): A + B·diag(-kd)·[0 I]
    Acl = A + B @ np.hstack([np.zeros((2, 2)), np.diag(-kd)])
    lam = np.linalg.eigvals(Acl)
    lam = lam[lam.imag > 0]
    zeta = np.sort(-lam.real / abs(lam))
    w = 2 * math.pi * np.array([120.0, 130.0])
    expect = np.sort(0.02 * np.sqrt(1 + 0 * w) + np.array([17 * 10, 13 * 20]) / (2 * m * w))
    assert zeta == pytest.approx(expect, rel=0.02)      # exact up to the ζ-dependent shift of ωd


def test_build_controller_rejects_unknown_mode():
    with pytest.raises(ValueError, match="unknown controller mode"):
        build_controller("lqr-x")
    assert np.all(build_controller("off").update([1.0, 1.0]) == 0.0)


# -- bad input never reaches the controller state (issue 9) -----------------------------

BAD_ERRORS = ([1e308, 0.0], [0.0, -1e308], [math.nan, 0.0], [math.inf, 0.0], [0.0, -math.inf],
              [2e-3, 0.0])                           # the last: finite, beyond the 1 mm range


@pytest.mark.parametrize("mode", ["p", "pid"])
def test_bad_errors_are_rejected_and_the_state_stays_finite(mode):
    """Before: one 1e308 measurement made the PID output NaN forever (until set_mode).
    Now every bad error is refused (counted, reason in last_fault) and the previous
    output is held; the state is untouched, so afterwards the controller gives exactly
    what it gives on the same sequence without the bad samples."""
    rng = np.random.default_rng(1)
    es = rng.normal(0.0, 2e-6, (40, 2))
    clean, hit = build_controller(mode), build_controller(mode)
    ref = [clean.update(e) for e in es]
    out = []
    for k, e in enumerate(es):
        out.append(hit.update(e))
        if k == 10:
            for bad in BAD_ERRORS:
                u = hit.update(np.array(bad))
                assert np.array_equal(u, out[-1])        # held
    assert hit.rejected == len(BAD_ERRORS) and "measurement range 0.001 m" in hit.last_fault
    np.testing.assert_array_equal(np.array(out), np.array(ref))
    assert hit.resets == 0


def test_a_non_finite_state_is_reset_and_counted():
    """Belt and braces: should the state ever hold a non-finite value (not reachable
    through update with the input check), the next update resets it, outputs 0 and
    counts it; the controller then works normally."""
    c = build_controller("pid")
    c.update([1e-6, 0.0])
    c.i[0] = math.inf
    assert np.array_equal(c.update([1e-6, 0.0]), [0.0, 0.0]) and c.resets == 1
    assert np.all(np.isfinite(c.i)) and np.all(np.isfinite(c.update([1e-6, 0.0])))

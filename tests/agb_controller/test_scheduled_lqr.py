"""Gain-scheduled LQR over speed (issue 14, agb_controller/scheduled_lqr.py):
design points from the single-point design (plus the valves and the
synchronous weight), one coordinate system along the grid, interpolation, frozen-speed stability and damping between the points,
the controller core against its linear law, bumpless switching, and the mode
on the controller node."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_controller.design_model import design_model
from agb_controller.lqr import augmented, design_from_params
from agb_controller.pid import MODES, build_controller
from agb_controller.scheduled_lqr import (
    ScheduledStateFeedbackController,
    align,
    flip_design_model,
    schedule_from_params,
)

RPM = math.pi / 30


@pytest.fixture(scope="module")
def sched():
    return schedule_from_params(load("controller"))


def test_grid_is_the_yaml_one_and_covers_the_speed_range(sched):
    cp, pp = load("controller"), load("plant")
    assert sched.rpms.tolist() == [float(v) for v in cp.get_any("lqr_scheduled.speeds_rpm")]
    assert sched.rpms[0] == 0.0 and sched.rpms[-1] == pp.float("fe_linear.max_rpm")


#: the schedule without lqr_scheduled's changes (valves, synchronous weight, integral weight): J4's design
_PLAIN = ["lqr_scheduled.design_valves=false", "lqr_scheduled.synchronous_weight=0.0",
          "lqr_scheduled.integral_weight=25.0"]   # J4's (lqr.r1)


def test_each_design_point_is_the_single_point_design_at_that_speed():
    """Without lqr_scheduled's additions, at 8,000 rpm (J4's design speed) the scheduled
    compensator IS the single-point LQR up to the modal coordinates' signs: K solves the
    same Riccati equation in coordinates x' = P x (P = diag(+-1)), so K' = K P exactly
    (round-off), and the regulator poles are the same."""
    d = design_from_params(load("controller"))
    plain = schedule_from_params(load("controller", _PLAIN + ["lqr_scheduled.speeds_rpm=[7000.0, 8000.0]"]))
    assert plain.layout == (8, 0, 0)
    m = plain.matrices(8000.0)
    s = np.sign(np.sum(m["K"] * d.K, axis=0))                     # per column
    assert set(np.unique(s)) <= {-1.0, 1.0}
    np.testing.assert_allclose(m["K"], d.K * s[None, :], rtol=1e-6, atol=1e-6 * np.abs(d.K).max())
    np.testing.assert_allclose(m["Ki"], d.Ki, rtol=1e-6)
    Fa, Ga = augmented(m["F"], m["G"], m["C"])
    Ka = np.hstack([m["K"], -m["Ki"]])
    reg = np.sort_complex(np.linalg.eigvals(Fa - Ga @ Ka))
    assert reg == pytest.approx(np.sort_complex(d.reg_poles), abs=1e-9)


def test_design_point_adds_the_valves_and_the_synchronous_filter(sched):
    """The compensator model of each design point is [rotor's 8 reduced states, 2 valve
    states per channel, the 2-state forward-whirl filter at the design speed]: the valve
    block is margins.valve_state_space at the small-signal slope, run open loop (zero
    rows of L); the filter is driven by the measurement (its rows of L are I, its rows
    of F are [C, 0, rho R(Omega Ts)] with rho = exp(-sigma_w Ts)), with unit gain for a
    forward whirl at the 1X and a much smaller one for a backward whirl."""
    from agb_controller.margins import small_signal_slope, valve_state_space
    from agb_controller.scheduled_lqr import synchronous_filter
    assert sched.layout == (8, 4, 2)
    cp = load("controller")
    sw = cp.float("lqr_scheduled.synchronous_bandwidth")
    Av = valve_state_space(small_signal_slope()[0])[0]
    for i, r in enumerate(sched.rpms):
        F, L, C = sched.F[i], sched.L[i], sched.C[i]
        np.testing.assert_array_equal(F[8:12, 8:12], np.kron(np.eye(2), Av))
        assert np.all(L[8:12] == 0.0) and np.array_equal(L[12:], np.eye(2))
        Aw, b = synchronous_filter(r, 2e-4, sw)
        np.testing.assert_allclose(F[12:, 12:], Aw, rtol=1e-15)
        np.testing.assert_array_equal(F[12:, :8], C[:, :8])
        th = r * RPM * 2e-4
        assert np.sort_complex(np.linalg.eigvals(Aw)) == pytest.approx(
            np.sort_complex(math.exp(-sw * 2e-4) * np.exp(np.array([1j, -1j]) * th)), abs=1e-12)
        # forward whirl X + iY = e^{i th k}: |r| = |b / (e^{i th} - rho e^{i th})| = 1
        gain = lambda z: abs(b / (z - (Aw[0, 0] + 1j * Aw[1, 0])))     # noqa: E731
        assert gain(np.exp(1j * th)) == pytest.approx(1.0, rel=1e-12)
        if r >= 3000.0:                                                # backward whirl at the 1X: rejected
            assert gain(np.exp(-1j * th)) < 0.6


def test_synchronous_filter_estimate_is_the_filter_of_the_measurement(sched):
    """In the running controller (interpolated between design points) the filter's states
    are the band filter of the measured y = r - e, whatever the observer's estimate."""
    c = build_controller("lqr_scheduled")
    c.set_speed(10500.0 * RPM)
    m = sched.matrices(10500.0)
    rng = np.random.default_rng(3)
    rf = np.zeros(2)
    for e in rng.normal(0.0, 1e-6, (40, 2)):
        c.update(e)
        rf = m["F"][12:, 12:] @ rf + (-e)
        np.testing.assert_allclose(c.xh[12:], rf, rtol=1e-9, atol=1e-18)


def test_alignment_is_a_signed_identity_and_catches_a_mode_swap():
    """Neighbouring design points: the overlap of the aligned bases is close to
    the identity on the eta block (same motion, same sign), and a basis whose
    modes are permuted is refused with a clear message."""
    pp = load("plant")
    a = design_model(7000.0, 2e-4, 4, pp)
    b = align(design_model(8000.0, 2e-4, 4, pp), a)
    E = (b.W @ a.T)[:4, :4]
    assert np.all(np.diag(E) > 0.9) and np.abs(E - np.diag(np.diag(E))).max() < 0.1
    flipped = flip_design_model(b, [-1, 1, -1, 1])
    assert np.all(np.sign(np.diag((align(flipped, a).W @ a.T)[:4, :4])) == 1)
    perm = [1, 0, 2, 3, 5, 4, 6, 7]
    swapped = flip_design_model(b, [1, 1, 1, 1])
    swapped.T, swapped.W = b.T[:, perm], b.W[perm]
    with pytest.raises(ValueError, match="mode 1 does not continue mode 1"):
        align(swapped, a)


def test_interpolation_is_exact_at_the_points_and_continuous_between(sched):
    """Bumpless across design points: the interpolated gains are continuous in
    speed (linear between points, no jump at a grid speed)."""
    for i, r in enumerate(sched.rpms):
        np.testing.assert_array_equal(sched.matrices(r)["K"], sched.K[i])
    fine = np.linspace(0.0, 12000.0, 481)                        # 25 rpm
    K = np.array([sched.matrices(r)["K"] for r in fine])
    jump = np.abs(np.diff(K, axis=0)).max()
    step = np.abs(np.diff(sched.K, axis=0)).max()                 # over one 1,000 rpm interval
    assert jump <= step * 25.0 / 1000.0 * (1 + 1e-9)
    assert np.array_equal(sched.matrices(-5.0)["K"], sched.K[0])
    assert np.array_equal(sched.matrices(1e5)["K"], sched.K[-1])


def test_controller_core_runs_the_interpolated_linear_law(sched):
    """ScheduledStateFeedbackController at a fixed speed = the linear law
    x̂+ = F x̂ + G u + L (y - C x̂), zi+ = zi + e, u = -K x̂ + Ki zi with the
    matrices interpolated there (no saturation); set_speed moves the matrices."""
    c = build_controller("lqr_scheduled")
    assert "lqr_scheduled" in MODES and isinstance(c, ScheduledStateFeedbackController)
    c.set_speed(7250.0 * RPM)
    assert c.rpm == pytest.approx(7250.0)
    m = sched.matrices(7250.0)
    rng = np.random.default_rng(2)
    x, zi = np.zeros(m["F"].shape[0]), np.zeros(2)
    for e in rng.normal(0.0, 1e-6, (50, 2)):
        u = -m["K"] @ x + m["Ki"] @ zi
        np.testing.assert_allclose(c.update(e), u, rtol=1e-9, atol=1e-15)
        x = m["F"] @ x + m["G"] @ u + m["L"] @ (-e - m["C"] @ x)
        zi = zi + e
    K0 = c.K.copy()
    c.set_speed(7250.5 * RPM)                                     # below the 1 rpm resolution: kept
    assert c.K is not None and np.array_equal(c.K, K0)
    c.set_speed(float("nan"))
    assert c.rpm == pytest.approx(7250.0)
    c.set_speed(11000.0 * RPM)
    np.testing.assert_array_equal(c.K, sched.matrices(11000.0)["K"])


@pytest.mark.parametrize("new", ["lqr_scheduled", "lqr", "pid_retuned"])
def test_mode_switch_is_bumpless(new):
    """After pid_retuned (or the LQR) has run, a new controller started with
    bumpless(u_prev, e) gives u_prev as its first command (the error held)."""
    old = build_controller("pid_retuned" if new != "pid_retuned" else "lqr")
    e = np.array([2e-6, -1e-6])
    for _ in range(30):
        u_prev = old.update(e)
    assert np.abs(u_prev).max() > 0.05
    c = build_controller(new)
    c.bumpless(u_prev, e)
    first = c.update(e)
    np.testing.assert_allclose(first, u_prev, rtol=1e-6 if new != "pid_retuned" else 1e-3,
                               atol=1e-12)
    # without bumpless the state-feedback controllers start from 0 V
    if new != "pid_retuned":
        assert np.all(build_controller(new).update(e) == 0.0)


def test_bumpless_ignores_a_bad_measurement():
    c = build_controller("lqr_scheduled")
    c.bumpless([1.0, -0.5], [math.nan, 0.0])
    np.testing.assert_allclose(c.update([0.0, 0.0]), [1.0, -0.5], atol=1e-9)
    c.bumpless([99.0, 0.0])                                        # clamped to the output limit
    assert c.update([0.0, 0.0])[0] == pytest.approx(c.limit)


def test_bad_speed_grid_is_a_one_line_error():
    from agb_common.params import ParamError
    for bad in ("[0.0, 5000.0, 4000.0]", "[]", "'fast'"):
        with pytest.raises(ParamError, match="lqr_scheduled.speeds_rpm"):
            schedule_from_params(load("controller", [f"lqr_scheduled.speeds_rpm={bad}"]))
    with pytest.raises(ParamError, match="lqr_scheduled.design_valves"):
        schedule_from_params(load("controller", ["lqr_scheduled.design_valves=3"]))
    with pytest.raises(ParamError, match="lqr_scheduled.synchronous_weight"):
        schedule_from_params(load("controller", ["lqr_scheduled.synchronous_weight=-1.0"]))


def test_disk_cache_gives_the_same_schedule(sched, tmp_path, monkeypatch):
    import agb_controller.scheduled_lqr as S
    monkeypatch.setenv("AGB_CACHE_DIR", str(tmp_path))
    cp = load("controller", ["lqr_scheduled.speeds_rpm=[7000.0, 8000.0]"])
    a = S.schedule_from_params(cp)
    assert list(tmp_path.glob("lqr_schedule_*.npz"))
    S._SCHEDULES.clear()
    b = S.schedule_from_params(cp)
    assert b.designs is None                                       # read from disk
    for k in ("F", "G", "C", "K", "Ki", "L"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    # the same design point as in the full grid; its modal basis is reached through another
    # chain of sign alignments, and the ill-conditioned Riccati solve carries that round-off
    # into K: measured 4e-7 relative on single entries, 5e-9 of max|K| (rtol 1e-5: a gain change
    # far below any effect on the closed loop's poles, which the margins tests resolve to ~1e-3)
    np.testing.assert_allclose(a.K[1], sched.matrices(8000.0)["K"], rtol=1e-5, atol=1e-6 * np.abs(a.K[1]).max())


@pytest.mark.ros
def test_node_schedules_on_the_measured_speed_and_switches_bumplessly(executor, ros_context):
    """The controller node in mode lqr_scheduled takes its plant's `speed`
    topic; a switch lqr_scheduled -> pid_retuned -> lqr_scheduled over the
    `mode` parameter keeps the command continuous."""
    from loop_peers import FakePeer, new_id, wait_paired
    from rclpy.parameter import Parameter

    from agb_controller.controller_node import ControllerNode
    from agb_msgs.msg import DiscDisplacement, RotorSpeed, ValveCommand

    ctrl = ControllerNode(context=ros_context, parameter_overrides=[Parameter("mode", value="lqr_scheduled")])
    plant = FakePeer(ros_context, "plant", upstream_role="controller", session=new_id())
    cmds = plant.sub(ValveCommand, "valve_command")
    pub, spd = plant.pub(DiscDisplacement, "displacement"), plant.pub(RotorSpeed, "speed")
    executor.add_node(ctrl)
    executor.add_node(plant.node)
    assert wait_paired(executor, (ctrl.link, plant.link))
    assert executor.spin_until(lambda: ctrl.link.state == "ready" and pub.get_subscription_count() > 0
                               and spd.get_subscription_count() > 0, 10.0)
    spd.publish(RotorSpeed(step=0, omega=9000.0 * RPM, tag=plant.tag))
    assert executor.spin_until(lambda: ctrl.ctrl.rpm == pytest.approx(9000.0), 5.0)
    k = 0

    def step(x, y):
        nonlocal k
        pub.publish(DiscDisplacement(step=k, x=x, y=y, tag=plant.tag))
        k += 1
        assert executor.spin_until(lambda: len(cmds) == k, 5.0)
        return np.array([cmds[-1].ux, cmds[-1].uy])

    for _ in range(40):
        u = step(3e-6, -2e-6)
    assert np.abs(u).max() > 0.05
    for mode in ("pid_retuned", "lqr_scheduled"):
        assert ctrl.set_parameters([Parameter("mode", value=mode)])[0].successful
        assert ctrl.mode == mode
        u_next = step(3e-6, -2e-6)
        np.testing.assert_allclose(u_next, u, rtol=2e-3, atol=1e-9)     # no bump
        for _ in range(5):
            u = step(3e-6, -2e-6)
    assert ctrl.ctrl.rpm == pytest.approx(9000.0)                       # the new one got the speed too

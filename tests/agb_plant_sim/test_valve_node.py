"""The valve node over real rclpy middleware: one state per command, and a
burst of NaN/inf/huge commands leaves the published state finite."""
from __future__ import annotations

import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from loop_peers import FakePeer, new_id, wait_paired  # noqa: E402

from agb_msgs.msg import ValveCommand, ValveState  # noqa: E402
from agb_plant_sim.valve_node import ValveNode  # noqa: E402


@pytest.fixture
def rig(ros_context, executor):
    """The valve node between a stand-in controller (publishing commands) and
    a stand-in plant (reading the states), paired through the handshake."""
    valve = ValveNode(context=ros_context)
    plant = FakePeer(ros_context, "plant", upstream_role="valve", session=new_id())
    ctrl = FakePeer(ros_context, "controller", upstream_role="plant")
    got = plant.sub(ValveState, "valve_state")
    pub = ctrl.pub(ValveCommand, "valve_command")
    for n in (valve, plant.node, ctrl.node):
        executor.add_node(n)
    # discovery and the handshake: 10 s only guards against a hang (typical < 1 s)
    assert wait_paired(executor, (ctrl.link, plant.link), (valve.link, ctrl.link))
    assert executor.spin_until(lambda: valve.link.state == "ready" and pub.get_subscription_count() > 0, 10.0)
    pub.tag = ctrl.tag
    return valve, pub, got, executor


def _cmd(pub, step, ux, uy):
    """A command of the stand-in controller (its tag: session and sender)."""
    return ValveCommand(step=step, ux=float(ux), uy=float(uy), tag=pub.tag)


def _finite(s: ValveState) -> bool:
    return all(np.all(np.isfinite(np.asarray(a))) for a in (s.position, s.gap, s.voltage, s.command))


def test_every_command_answered(rig):
    valve, pub, got, ex = rig
    n = 50
    for k in range(n):
        pub.publish(_cmd(pub, k, 0.5 * math.sin(k / 5), -0.3))
    # 50 messages on localhost: 10 s bound only guards against a hang
    assert ex.spin_until(lambda: len(got) >= n, 10.0)
    ex.spin_until(lambda: False, 0.2)          # nothing extra arrives
    assert len(got) == n
    assert [s.step for s in got] == list(range(n))
    s = got[-1]
    assert _finite(s) and s.rejected_commands == 0
    # bottom, top, left, right = 5 + ux, 5 - ux, 5 + uy, 5 - uy (exact: no clamping)
    ux = 0.5 * math.sin((n - 1) / 5)
    assert np.allclose(s.command, [5 + ux, 5 - ux, 4.7, 5.3], atol=1e-12)
    assert np.allclose(np.asarray(s.gap) + np.asarray(s.position), 45e-6, atol=1e-15)
    assert not any(s.saturated)


def test_burst_of_bad_commands(rig):
    valve, pub, got, ex = rig
    pub.publish(_cmd(pub, 0, 1.0, -1.0))
    assert ex.spin_until(lambda: len(got) >= 1, 5.0)
    bad = [math.nan, math.inf, -math.inf]
    burst = []
    for k in range(1, 61):
        kind = k % 4
        if kind == 3:
            burst.append(_cmd(pub, k, 1e308 * (-1) ** k, -1e300))          # huge, finite
        else:
            burst.append(_cmd(pub, k, bad[kind], bad[(kind + 1) % 3]))     # non-finite
    for m in burst:
        pub.publish(m)
    assert ex.spin_until(lambda: len(got) >= 61, 10.0)
    assert len(got) == 61
    assert all(_finite(s) for s in got)
    n_bad = sum(1 for k in range(1, 61) if k % 4 != 3)
    assert got[-1].rejected_commands == n_bad == valve.valves.rejected_commands
    assert all(0.0 <= v <= 10.0 for s in got for v in s.voltage)
    assert all(0.0 <= p <= 45e-6 for s in got for p in s.position)
    # huge commands are clamped and flagged
    huge = [s for s in got if s.step % 4 == 3]
    assert huge and all(all(s.saturated) for s in huge)
    # the node keeps working after the burst
    pub.publish(_cmd(pub, 100, 0.0, 0.0))
    assert ex.spin_until(lambda: got[-1].step == 100, 5.0)
    assert np.allclose(got[-1].command, 5.0)


def test_overrides_parameter(ros_context, executor):
    node = ValveNode(context=ros_context, parameter_overrides=[
        rclpy.parameter.Parameter("overrides", rclpy.parameter.Parameter.Type.STRING_ARRAY,
                                  ["pd.enabled=false", "node.steps_per_command=2"])])
    executor.add_node(node)
    assert node.valves.prm.pd_enabled is False and node.valves.steps_per_command == 2

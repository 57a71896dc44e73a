"""Node health on /diagnostics (agb_common/diagnostics.py): the shared
mapping from counters and states to OK/WARN/ERROR, and the levels a
subscriber sees from the nodes before and after a fault."""
from __future__ import annotations

import math

import pytest

from agb_common.diagnostics import ERROR, OK, WARN, Check, assess

CHECKS = [Check("rejected", WARN, "rejected inputs"), Check("tripped", ERROR, "watchdog tripped", kind="state")]


def test_a_count_fires_only_while_it_grows_and_a_state_while_it_holds():
    assert assess({"rejected": 0, "tripped": False}, CHECKS) == (OK, "OK")
    level, text = assess({"rejected": 3, "tripped": False}, CHECKS, {"rejected": 1})
    assert level == WARN and text == "WARN: 2 new rejected inputs"
    assert assess({"rejected": 3, "tripped": False}, CHECKS, {"rejected": 3})[0] == OK   # fault over
    level, text = assess({"rejected": 4, "tripped": True}, CHECKS, {"rejected": 3})
    assert level == ERROR and text == "ERROR: 1 new rejected inputs; watchdog tripped"     # highest wins
    assert assess({"rejected": 0}, CHECKS, {"rejected": 5})[0] == OK                       # counter reset
    with pytest.raises(ValueError, match="kind"):
        Check("x", WARN, "x", kind="latched")


# -- over ROS ------------------------------------------------------------------------
def _levels(diags: list, name: str) -> list[tuple[int, str]]:
    return [(s.level[0], s.message) for d in diags for s in d.status if s.name.startswith(name)]


def _listener(ros_context):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    node = Node("diag_listener", context=ros_context)
    diags: list = []
    node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    return node, diags


@pytest.mark.ros
def test_controller_reports_ok_then_warn_on_a_bad_measurement_then_error_on_the_watchdog(executor, ros_context):
    from rclpy.parameter import Parameter
    from test_nodes_bad_input import _controller_rig

    from agb_controller.controller_node import ControllerNode
    from agb_msgs.msg import DiscDisplacement
    listener, diags = _listener(ros_context)
    executor.add_node(listener)
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=["watchdog=0.3"])])
    plant, pub, cmds, _ = _controller_rig(executor, ros_context, ctrl)
    name = "/controller: controller"
    assert executor.spin_until(lambda: _levels(diags, name), 5.0)
    assert _levels(diags, name)[-1] == (OK, "OK")
    pub.publish(DiscDisplacement(step=0, x=1e-6, y=0.0, tag=plant.tag))
    pub.publish(DiscDisplacement(step=1, x=math.nan, y=0.0, tag=plant.tag))   # the fault
    assert executor.spin_until(lambda: any(lv == WARN for lv, _ in _levels(diags, name)), 5.0)
    warn = next(m for lv, m in _levels(diags, name) if lv == WARN)
    assert "1 new rejected measurements" in warn
    # then silence: the watchdog trips and the controller reports ERROR while it holds
    assert executor.spin_until(lambda: any(lv == ERROR for lv, _ in _levels(diags, name)), 5.0)
    err = next(m for lv, m in _levels(diags, name) if lv == ERROR)
    assert "watchdog tripped" in err
    values = {kv.key: kv.value for d in diags for s in d.status if s.name == name for kv in s.values}
    assert values["rejected_measurements"] == "1" and values["watchdog_tripped"] == "true"


@pytest.mark.ros
def test_plant_reports_warn_when_degraded_and_error_at_the_bias(executor, ros_context):
    from loop_peers import FakePeer, wait_paired
    from rclpy.parameter import Parameter

    from agb_msgs.msg import DiscDisplacement, ValveCommand
    from agb_plant_sim.plant_node import PlantNode
    listener, diags = _listener(ros_context)
    executor.add_node(listener)
    plant = PlantNode(context=ros_context, namespace="/dg", parameter_overrides=[
        Parameter("overrides", value=["model=equivalent_2dof", "loop.valves=internal"]),
        Parameter("command_timeout", value=30.0), Parameter("input_hold", value=0.05)])
    ctrl = FakePeer(ros_context, "controller", upstream_role="plant", namespace="/dg")
    meas = ctrl.sub(DiscDisplacement, "displacement")
    _pub = ctrl.pub(ValveCommand, "valve_command")
    executor.add_node(plant)
    executor.add_node(ctrl.node)
    assert wait_paired(executor, (ctrl.link, plant.link), (plant.link, ctrl.link))
    ctrl.ready()
    name = "/dg/plant: plant"
    assert executor.spin_until(lambda: plant.state == "running" and meas and _levels(diags, name), 10.0)
    assert _levels(diags, name)[0] == (OK, "OK")          # step 0 out, waiting for its answer: healthy
    # the fault: the controller stays silent past a timeout of 50 ms -> degraded (WARN), then the
    # input is lost beyond input_hold (ERROR)
    assert plant.set_parameters([Parameter("command_timeout", value=0.05)])[0].successful
    assert executor.spin_until(lambda: any(lv == ERROR for lv, _ in _levels(diags, name)), 10.0)
    seen = [lv for lv, _ in _levels(diags, name)]
    assert WARN in seen[:seen.index(ERROR)] or "degraded" in _levels(diags, name)[seen.index(ERROR)][1]
    err = next(m for lv, m in _levels(diags, name) if lv == ERROR)
    assert "valves at the bias" in err and "degraded" in err


@pytest.mark.ros
def test_every_loop_node_reports_ok_on_diagnostics_when_healthy(executor, ros_context, tmp_path):
    from agb_identification.identifier_node import IdentifierNode
    from agb_plant_sim.valve_node import ValveNode
    from agb_tools.recorder_node import RecorderNode
    from agb_tools.runup_node import RunupNode
    listener, diags = _listener(ros_context)
    executor.add_node(listener)
    nodes = [ValveNode(context=ros_context, namespace="/dh"), RunupNode(context=ros_context, namespace="/dh"),
             IdentifierNode(context=ros_context, namespace="/dh"),
             RecorderNode(bag=str(tmp_path / "b"), topics=["displacement"], context=ros_context, namespace="/dh")]
    for n in nodes:
        executor.add_node(n)
    names = ["/dh/valve: valves", "/dh/runup: runup", "/dh/identifier: identifier", "/dh/recorder: recorder"]
    assert executor.spin_until(lambda: all(_levels(diags, n) for n in names), 10.0)
    assert all(_levels(diags, n)[0] == (OK, "OK") for n in names)

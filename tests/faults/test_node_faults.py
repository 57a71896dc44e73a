"""Fault matrix, node rows (issue 9): bursts, out-of-range service calls,
runtime parameter changes and bad command lines, over real nodes.

| case | expected |
|---|---|
| 10,000 measurements in one burst to the controller | 10,000 commands, one per step, in order; nothing dropped |
| 10,000 commands in one burst to the valve node | 10,000 valve states, one per step, in order |
| trigger_impact with duration 1e308, inf, NaN, -1, force 1e308 N | refused with the limit named, counted; the plant steps on |
| impact topic with 1e308 N | refused, counted, displacement stays physical |
| `set_parameters(mode=...)` on the controller | a valid mode is applied (the controller changes), a bad one refused with a reason |
| bad values on a node's command line | one line naming the parameter, exit status 2, no traceback |
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys

import pytest
from loop_peers import FakePeer, new_id, wait_paired
from rclpy.node import Node
from rclpy.parameter import Parameter

from agb_msgs.msg import DiscDisplacement, ImpactForce, PlantStatus, ValveCommand, ValveState

pytestmark = pytest.mark.ros

BURST = 10_000


def _wait_all(executor, got, n, what):
    # a condition, not a time: the limit only bounds a broken run
    assert executor.spin_until(lambda: len(got) >= n, 600.0), f"{what}: {len(got)} of {n}"


def test_controller_answers_every_measurement_of_a_10000_burst(executor, ros_context):
    """Before: 859 of 10,000 answered, nothing logged. The burst is published
    without spinning the controller (it is busy or descheduled): its keep-all
    reader and the writer's 10,000-sample history hold every sample."""
    from agb_controller.controller_node import ControllerNode
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[Parameter("mode", value="pid")])
    plant = FakePeer(ros_context, "plant", upstream_role="controller", session=new_id())
    cmds = plant.sub(ValveCommand, "valve_command")
    pub = plant.pub(DiscDisplacement, "displacement")
    executor.add_node(ctrl)
    executor.add_node(plant.node)
    assert wait_paired(executor, (ctrl.link, plant.link))
    assert executor.spin_until(lambda: ctrl.link.state == "ready" and pub.get_subscription_count() > 0, 10.0)
    for k in range(BURST):
        pub.publish(DiscDisplacement(step=k, x=1e-6 * math.sin(0.01 * k), y=0.0, tag=plant.tag))
    _wait_all(executor, cmds, BURST, "commands")
    assert [c.step for c in cmds] == list(range(BURST))
    assert ctrl.stale == 0 and ctrl.duplicates == 0 and ctrl.rejected == 0
    assert all(math.isfinite(c.ux) for c in cmds)


def test_valve_node_answers_every_command_of_a_10000_burst(executor, ros_context):
    """Before: 613 of 10,000 answered."""
    from agb_plant_sim.valve_node import ValveNode
    valve = ValveNode(context=ros_context)
    plant = FakePeer(ros_context, "plant", upstream_role="valve", session=new_id())
    ctrl = FakePeer(ros_context, "controller", upstream_role="plant")
    states = plant.sub(ValveState, "valve_state")
    pub = ctrl.pub(ValveCommand, "valve_command")
    for n in (valve, plant.node, ctrl.node):
        executor.add_node(n)
    assert wait_paired(executor, (ctrl.link, plant.link), (valve.link, ctrl.link))
    assert executor.spin_until(lambda: valve.link.state == "ready" and pub.get_subscription_count() > 0, 10.0)
    for k in range(BURST):
        pub.publish(ValveCommand(step=k, ux=math.sin(0.01 * k), uy=0.0, tag=ctrl.tag))
    _wait_all(executor, states, BURST, "valve states")
    assert [s.step for s in states] == list(range(BURST))
    assert valve.stale == 0 and valve.duplicates == 0 and valve.commands_received == BURST


@pytest.fixture
def free_plant(executor, ros_context):
    """A free-running 2-DOF plant (no loop peers needed) and a probe."""
    from agb_msgs.srv import TriggerImpact
    from agb_plant_sim.plant_node import PlantNode
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=["model=equivalent_2dof", "loop.valves=internal"]),
        Parameter("lockstep", value=False),
        Parameter("allowed_callers", value=["*"])])    # the probe calls trigger_impact (no loop key)
    from agb_common.qos import STATE_SUB, STREAM_SUB
    probe = Node("probe", context=ros_context)
    disp, status = [], []
    probe.create_subscription(DiscDisplacement, "displacement", disp.append, STREAM_SUB)
    probe.create_subscription(PlantStatus, "plant_status", status.append, STATE_SUB)
    cli = probe.create_client(TriggerImpact, "trigger_impact")
    executor.add_node(plant)
    executor.add_node(probe)
    assert executor.spin_until(lambda: cli.service_is_ready() and plant.state == "running", 30.0)

    def call(fx, fy, duration):
        fut = cli.call_async(TriggerImpact.Request(fx=fx, fy=fy, duration=duration))
        assert executor.spin_until(fut.done, 30.0)
        return fut.result()
    return plant, probe, disp, status, call


def test_trigger_impact_out_of_range_is_refused_and_the_plant_steps_on(executor, free_plant):
    """Before: duration 1e308 killed the plant (OverflowError); 1e308 N was
    accepted (displacement ~1e300 m). Now each is refused naming the limit
    (plant.yaml limits.impact_force / impact_duration), counted in
    plant_status, and a valid impact afterwards is accepted."""
    plant, probe, disp, status, call = free_plant
    for fx, fy, d, why in ((50.0, 0.0, 1e308, "impact duration must lie in (0, 0.1]"),
                           (50.0, 0.0, math.inf, "finite forces and duration"),
                           (50.0, 0.0, math.nan, "finite forces and duration"),
                           (50.0, 0.0, -1.0, "impact duration must lie in (0, 0.1]"),
                           (1e308, 0.0, 1e-3, "exceeds limits.impact_force = 1000"),
                           (0.0, -1e308, 1e-3, "exceeds limits.impact_force = 1000")):
        r = call(fx, fy, d)
        assert not r.accepted and why in r.message, r.message
    k = plant.sim.k
    assert executor.spin_until(lambda: plant.sim.k > k + 50, 30.0)          # still stepping
    assert executor.spin_until(lambda: status and status[-1].rejected_impacts == 6, 10.0)
    assert call(50.0, 0.0, 1e-3).accepted
    assert plant.rejected_impacts == 6


def test_impact_topic_1e308_is_refused_and_the_response_stays_physical(executor, free_plant):
    plant, probe, disp, status, call = free_plant
    pub = probe.create_publisher(ImpactForce, "impact", 10)
    assert executor.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)
    pub.publish(ImpactForce(fx=1e308, fy=0.0))
    assert executor.spin_until(lambda: plant.rejected_impacts == 1, 10.0)
    n = len(disp)
    assert executor.spin_until(lambda: len(disp) > n + 100, 30.0)
    # 1 mm: far beyond any hammer response of the 2-DOF rig (J2/J3: < 30 % of a 25 um gap)
    assert all(abs(m.x) < 1e-3 and abs(m.y) < 1e-3 for m in disp)


def test_controller_mode_set_through_set_parameters_is_applied(executor, ros_context):
    """Before: set_parameters(mode="off") returned success and changed nothing."""
    from agb_controller.controller_node import ControllerNode
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[Parameter("mode", value="pid")])
    executor.add_node(ctrl)
    assert ctrl.mode == "pid"
    (res,) = ctrl.set_parameters([Parameter("mode", value="off")])
    assert res.successful and ctrl.mode == "off" and ctrl.get_parameter("mode").value == "off"
    (res,) = ctrl.set_parameters([Parameter("mode", value="bogus")])
    assert not res.successful and "mode" in res.reason and ctrl.mode == "off"


_BAD_ARGS = [
    ("agb-plant-node", ["-p", "overrides:=5"], "parameter overrides"),
    ("agb-plant-node", ["-p", "command_timeout:=fast"], "parameter command_timeout"),
    ("agb-plant-node", ["-p", "command_timeout:=-1.0"], "parameter command_timeout"),
    ("agb-controller-node", ["-p", "mode:=bogus"], "parameter mode"),
    ("agb-runup", ["-p", "rate_rpm_s:=-5.0"], "parameter rate_rpm_s"),
    ("agb-valve-node", ["-p", "overrides:=['pd.kp=fast']"], "pd.kp"),
    ("agb-plant-node", ["-p", "overrides:=['model=nope'"], "not valid YAML"),          # malformed YAML
]


@pytest.mark.parametrize("exe,args,why", _BAD_ARGS, ids=[f"{e}:{a[1]}" for e, a, _ in _BAD_ARGS])
def test_bad_command_line_value_is_one_line_and_exit_2(exe, args, why, tmp_path):
    """Before: Python tracebacks (rc 1), or the value accepted. The node as
    `ros2 run` starts it (its console script) in its own process."""
    path = shutil.which(exe, path=os.path.dirname(sys.executable))
    assert path
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path))
    p = subprocess.run([path, "--ros-args", *args], capture_output=True, text=True, timeout=120, env=env)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2, p.stderr[-2000:]
    assert len(lines) == 1 and why in lines[0] and "Traceback" not in p.stderr, p.stderr

"""Scheduled speed commands (SpeedCommand.start_time, issue 10), the plant node
driven directly: a command whose start time lies ahead is applied at the start
of exactly its due step (the first step k with k Ts >= start_time), before that
step is computed, whenever it arrived; a newer accepted command replaces a
pending one (an immediate one cancels it); a bad start_time is refused and
counted and leaves the pending one alone; a command that comes after its start
time is applied at once and counted late."""
from __future__ import annotations

import pytest
from loop_peers import FakePeer, wait_paired
from rclpy.parameter import Parameter

from agb_common.qos import COMMAND_PUB
from agb_msgs.msg import DiscDisplacement, SpeedCommand, ValveCommand

pytestmark = pytest.mark.ros

DT_NS = 200_000                              # the plant's Ts = 0.2 ms


@pytest.fixture
def rig(executor, ros_context):
    from agb_plant_sim.plant_node import PlantNode
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=["model=equivalent_2dof", "loop.valves=internal"]),
        Parameter("command_timeout", value=30.0)])
    ctrl = FakePeer(ros_context, "controller", upstream_role="plant")
    runup = FakePeer(ros_context, "runup", upstream_role="plant")
    meas = ctrl.sub(DiscDisplacement, "displacement")
    answer = ctrl.pub(ValveCommand, "valve_command")
    speed = runup.pub(SpeedCommand, "speed_command", COMMAND_PUB)
    for n in (plant, ctrl.node, runup.node):
        executor.add_node(n)
    assert wait_paired(executor, (ctrl.link, plant.link), (plant.link, ctrl.link), (runup.link, plant.link))
    ctrl.ready()
    runup.ready()
    assert executor.spin_until(lambda: plant.state == "running" and meas, 10.0)    # step 0 is out
    assert executor.spin_until(lambda: plant._runup_sender() == runup.link.sender)
    applied = []                             # (step at the call, omega, acceleration) of every set_speed
    set_speed = plant.sim.set_speed

    def spy(w, a=0.0):
        applied.append((plant.sim.k, w, a))
        set_speed(w, a)
    plant.sim.set_speed = spy
    taken = [0]                              # speed commands that reached _apply_speed
    apply_speed = plant._apply_speed

    def count(msg):
        taken[0] += 1
        apply_speed(msg)
    plant._apply_speed = count
    stamp = [0]

    def command(omega, start_ns=0, acc=0.0, sec=None):
        """Publish a speed command (issued now) and wait until the plant has taken it."""
        n = taken[0]
        msg = SpeedCommand(omega=omega, acceleration=acc, tag=runup.tag)
        stamp[0] += 1
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, stamp[0]
        msg.start_time.sec, msg.start_time.nanosec = divmod(start_ns, 1_000_000_000)
        if sec is not None:
            msg.start_time.sec = sec
        speed.publish(msg)
        assert executor.spin_until(lambda: taken[0] > n, 5.0)

    def step_to(k):
        """Answer the plant's steps until it has published the measurement of step k."""
        while plant.sim.k < k:
            j = plant.sim.k
            answer.publish(ValveCommand(step=j, ux=0.0, uy=0.0, tag=ctrl.tag))
            assert executor.spin_until(lambda: plant.sim.k > j, 5.0)
    return plant, command, step_to, applied


def test_a_scheduled_command_is_applied_at_exactly_its_due_step(rig):
    plant, command, step_to, applied = rig
    step_to(3)
    command(100.0, 10 * DT_NS)                       # t = 2 ms: due at step 10
    command(100.0, 10 * DT_NS)                       # the same again: still step 10
    assert plant._speed_due == 10 and applied == []
    step_to(12)
    assert applied == [(10, 100.0, 0.0)]             # at the start of step 10, before it was computed
    assert plant.sim.omega_target == 100.0 and plant.late_speed == 0
    # a start time between two steps: the first step at or after it (ceil), here 21
    command(120.0, 20 * DT_NS + 1, acc=50.0)
    step_to(25)
    assert applied[1:] == [(21, 120.0, 50.0)]
    # a newer scheduled command replaces the pending one
    command(200.0, 40 * DT_NS)
    command(300.0, 45 * DT_NS)
    step_to(50)
    assert applied[2:] == [(45, 300.0, 0.0)]


def test_an_immediate_command_cancels_a_pending_one(rig):
    plant, command, step_to, applied = rig
    command(200.0, 30 * DT_NS)                       # the ramp, scheduled
    step_to(20)
    command(0.0)                                     # the abort: start_time zero, at once
    assert applied == [(20, 0.0, 0.0)]
    step_to(40)
    assert applied == [(20, 0.0, 0.0)] and plant.sim.omega_target == 0.0   # the ramp never came
    # a start time not later than the current step's: at once too (t = step 40 exactly: on time)
    command(50.0, 40 * DT_NS)
    assert applied[1:] == [(40, 50.0, 0.0)] and plant.late_speed == 0


def test_bad_or_late_start_times(rig):
    plant, command, step_to, applied = rig
    command(200.0, 30 * DT_NS)
    command(300.0, sec=-1)                           # negative start time: refused, counted
    assert plant.rejected_speed == 1 and plant._speed_due == 30
    assert plant.health()["rejected_speed_commands"] == 1
    step_to(31)
    assert applied == [(30, 200.0, 0.0)]             # the pending one was left alone
    command(400.0, 25 * DT_NS)                       # its start (step 25) has passed: at once, late
    assert applied[1:] == [(31, 400.0, 0.0)] and plant.late_speed == 1
    assert plant.health()["late_speed_commands"] == 1

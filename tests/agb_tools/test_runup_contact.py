"""The run-up node reacts to sleeve contact reported in bearing_state (issue 11):
counts the plant's contact events and peak contact force, and with
``on_contact: abort`` commands the speed to 0 and ends the run."""
from __future__ import annotations

import pytest
from builtin_interfaces.msg import Time
from loop_peers import FakePeer, new_id, wait_paired
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from agb_msgs.msg import BearingState, RotorSpeed, SpeedCommand

pytestmark = pytest.mark.ros

RPM = 2 * 3.141592653589793 / 60


def _stamp(t: float) -> Header:
    return Header(stamp=Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9))))


@pytest.mark.parametrize("on_contact", ["continue", "abort"])
def test_runup_node_follows_contact_and_aborts_on_it(executor, ros_context, on_contact):
    from agb_tools.runup_node import RunupNode
    runup = RunupNode(context=ros_context, parameter_overrides=[
        Parameter("start_rpm", value=1000.0), Parameter("end_rpm", value=9000.0),
        Parameter("rate_rpm_s", value=4000.0), Parameter("dwell", value=0.0),
        Parameter("on_contact", value=on_contact)])
    plant = FakePeer(ros_context, "plant", session=new_id())
    cmds = plant.sub(SpeedCommand, "speed_command")
    speed = plant.pub(RotorSpeed, "speed")
    bearing = plant.pub(BearingState, "bearing_state")
    executor.add_node(runup)
    executor.add_node(plant.node)
    assert wait_paired(executor, (runup.link, plant.link))
    assert executor.spin_until(lambda: speed.get_subscription_count() > 0 and bearing.get_subscription_count() > 0)
    rpm = 2 * 3.141592653589793 / 60
    for k, (t, r) in enumerate([(0.0, 1000.0), (0.01, 1000.0), (0.5, 3000.0)]):
        speed.publish(RotorSpeed(header=_stamp(t), step=k, omega=r * rpm, tag=plant.tag))
    assert executor.spin_until(lambda: runup.phase == "ramp")
    bearing.publish(BearingState(header=_stamp(0.5), step=2, contact=False, contact_events=0, tag=plant.tag))
    bearing.publish(BearingState(header=_stamp(0.6), step=3, contact=True, contact_force=40.0,
                                 contact_force_peak=120.0, contact_events=1, tag=plant.tag))
    assert executor.spin_until(lambda: runup.contact_events == 1)
    assert runup.contact_peak == 120.0 and runup.contact_samples == 1
    if on_contact == "abort":
        assert executor.spin_until(lambda: cmds and cmds[-1].omega == 0.0)
        assert runup.done and runup.aborted is not None and runup.phase == "aborted"
        # at once (start_time zero): the plant drops a pending scheduled command for it
        assert (cmds[-1].start_time.sec, cmds[-1].start_time.nanosec) == (0, 0)
    else:
        executor.spin_until(lambda: False, 0.2)
        assert not runup.done and runup.aborted is None and cmds[-1].omega == pytest.approx(9000.0 * rpm)


def test_runup_node_schedules_the_ramp_when_the_dwell_begins(executor, ros_context):
    """Issue 10: on the sample that enters the dwell (t_d) the ramp's command goes out at
    once with start_time = t_d + dwell (integer ns), so the plant starts the ramp at that
    step however late the command arrives within the dwell; the phases follow the samples
    on integer ns (ramp from the sample at t_d + dwell, not one step later)."""
    from agb_tools.runup_node import RunupNode
    runup = RunupNode(context=ros_context, parameter_overrides=[
        Parameter("start_rpm", value=1000.0), Parameter("end_rpm", value=2000.0),
        Parameter("rate_rpm_s", value=4000.0), Parameter("dwell", value=0.1), Parameter("hold", value=0.0002)])
    plant = FakePeer(ros_context, "plant", session=new_id())
    cmds = plant.sub(SpeedCommand, "speed_command")
    speed = plant.pub(RotorSpeed, "speed")
    executor.add_node(runup)
    executor.add_node(plant.node)
    assert wait_paired(executor, (runup.link, plant.link))
    assert executor.spin_until(lambda: speed.get_subscription_count() > 0 and len(cmds) == 1)
    start = cmds[0]                                   # the start speed, at once, at the drive's rate
    assert start.omega == pytest.approx(1000.0 * RPM) and start.acceleration == 0.0
    assert (start.start_time.sec, start.start_time.nanosec) == (0, 0)
    dt = 2e-4
    for k, r in ((1, 500.0), (1511, 1000.0)):        # reaches the start speed at step 1511
        speed.publish(RotorSpeed(header=_stamp(k * dt), step=k, omega=r * RPM, tag=plant.tag))
    assert executor.spin_until(lambda: len(cmds) == 2)
    ramp = cmds[1]
    assert runup.phase == "dwell"
    assert ramp.omega == pytest.approx(2000.0 * RPM) and ramp.acceleration == pytest.approx(4000.0 * RPM)
    assert (ramp.header.stamp.sec, ramp.header.stamp.nanosec) == (0, 302_200_000)      # issued at t_d
    assert (ramp.start_time.sec, ramp.start_time.nanosec) == (0, 402_200_000)          # t_d + 0.1 s
    speed.publish(RotorSpeed(header=_stamp(2010 * dt), step=2010, omega=1000.0 * RPM, tag=plant.tag))
    executor.spin_until(lambda: False, 0.1)
    assert runup.phase == "dwell"                     # 0.0998 s into the dwell
    speed.publish(RotorSpeed(header=_stamp(2011 * dt), step=2011, omega=1000.0 * RPM, tag=plant.tag))
    assert executor.spin_until(lambda: runup.phase == "ramp")    # the sample at t_d + dwell exactly
    for k, r in ((4511, 2000.0), (4512, 2000.0)):
        speed.publish(RotorSpeed(header=_stamp(k * dt), step=k, omega=r * RPM, tag=plant.tag))
    assert executor.spin_until(lambda: runup.done)
    assert len(cmds) == 2                             # no command when the dwell ends

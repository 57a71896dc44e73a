"""Bad input over ROS: non-finite measurements and commands are rejected and
counted, the last valid value is held, the lock-step goes on, and a missing
peer trips the watchdog / timeout instead of stalling."""
from __future__ import annotations

import math

import numpy as np
import pytest
from loop_peers import FakePeer, new_id, wait_paired
from rclpy.parameter import Parameter

from agb_msgs.msg import ControllerStatus, DiscDisplacement, ValveCommand

pytestmark = pytest.mark.ros


def _controller_rig(executor, ros_context, ctrl):
    """The controller between a stand-in plant (publishing measurements, reading
    its commands as a plant with in-process valves does), paired."""
    plant = FakePeer(ros_context, "plant", upstream_role="controller", session=new_id())
    cmds = plant.sub(ValveCommand, "valve_command")
    status = plant.sub(ControllerStatus, "controller_status")
    pub = plant.pub(DiscDisplacement, "displacement")
    executor.add_node(ctrl)
    executor.add_node(plant.node)
    assert wait_paired(executor, (ctrl.link, plant.link))
    assert executor.spin_until(lambda: ctrl.link.state == "ready" and pub.get_subscription_count() > 0, 10.0)
    return plant, pub, cmds, status


def test_controller_rejects_non_finite_measurements(executor, ros_context):
    from agb_controller.controller_node import ControllerNode
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[Parameter("status_every", value=1)])
    plant, pub, cmds, status = _controller_rig(executor, ros_context, ctrl)
    seq = [1e-6, math.nan, math.inf, -math.inf, 2e-6]
    for k, x in enumerate(seq):
        pub.publish(DiscDisplacement(step=k, x=x, y=0.0, tag=plant.tag))
    assert executor.spin_until(lambda: len(cmds) == len(seq) and len(status) >= len(seq))
    assert [c.step for c in cmds] == list(range(len(seq)))        # every step answered
    ux = np.array([c.ux for c in cmds])
    assert np.all(np.isfinite(ux))
    assert ux[1] == ux[2] == ux[3] == ux[0]                        # held during the bad samples
    assert status[-1].rejected_measurements == 3


def test_controller_watchdog_trips_when_measurements_stop(executor, ros_context):
    from agb_controller.controller_node import ControllerNode
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=["watchdog=0.05"])])
    plant, pub, cmds, status = _controller_rig(executor, ros_context, ctrl)
    assert not executor.spin_until(lambda: any(s.watchdog_tripped for s in status), 0.3)  # not armed yet
    pub.publish(DiscDisplacement(step=0, x=0.0, y=0.0, tag=plant.tag))
    assert executor.spin_until(lambda: any(s.watchdog_tripped for s in status), 2.0)
    tripped = next(s for s in status if s.watchdog_tripped)
    assert tripped.measurement_age >= 0.05


def test_plant_holds_last_command_and_survives_a_silent_controller(executor, ros_context):
    from agb_plant_sim.plant_node import PlantNode
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=["model=equivalent_2dof", "loop.valves=internal"]),
        Parameter("command_timeout", value=0.05)])
    ctrl = FakePeer(ros_context, "controller", upstream_role="plant")
    meas = ctrl.sub(DiscDisplacement, "displacement")
    pub = ctrl.pub(ValveCommand, "valve_command")
    executor.add_node(plant)
    executor.add_node(ctrl.node)
    assert wait_paired(executor, (ctrl.link, plant.link), (plant.link, ctrl.link))
    ctrl.ready()
    assert executor.spin_until(lambda: plant.state == "running" and meas)      # step 0 is out
    pub.publish(ValveCommand(step=plant.sim.k, ux=1.0, uy=0.0, tag=ctrl.tag))
    assert executor.spin_until(lambda: plant.sim.k >= 1)
    pub.publish(ValveCommand(step=plant.sim.k, ux=math.nan, uy=0.0, tag=ctrl.tag))
    assert executor.spin_until(lambda: plant.rejected_commands == 1 and plant.sim.k >= 2)
    assert plant.u.tolist() == [1.0, 0.0]                           # last valid command held
    k = plant.sim.k
    assert executor.spin_until(lambda: plant.sim.k >= k + 3, 3.0)   # no controller: timeout steps
    assert plant.missed_commands >= 3 and plant.state == "degraded"
    assert all(np.isfinite([m.x for m in meas]))

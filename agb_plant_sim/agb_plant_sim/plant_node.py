"""``plant_node``: the simulated rotor-bearing rig over ROS 2.

Topics (relative names; put the node in a namespace such as ``/agb``):

* publishes ``displacement`` (agb_msgs/DiscDisplacement) every step,
  ``speed`` (agb_msgs/RotorSpeed) every step, ``impact_force``
  (agb_msgs/ImpactForce, the rig's hammer force transducer) every step
  while a hammer pulse acts (``step`` = the sample over which the force is
  held, so the displacement of ``step + 1`` is the first to feel it),
  ``bearing_state``
  (agb_msgs/BearingState: journal position, film force, touchdown) every
  ``bearing_every`` steps when the model has a bearing, ``/clock`` every
  ``clock_every`` steps (simulated time for ``use_sim_time`` nodes);
* subscribes ``valve_command`` (agb_msgs/ValveCommand),
  ``speed_command`` (agb_msgs/SpeedCommand), ``impact`` (agb_msgs/ImpactForce);
* service ``trigger_impact`` (agb_msgs/TriggerImpact): half-sine hammer pulse.

Stepping (ROS parameter ``lockstep``, default true): after publishing the
measurement of step k the plant waits for the ``valve_command`` that answers
step k, then advances one sample Ts. If none arrives within
``command_timeout`` seconds of wall time it advances with the last valid
command (counted in ``missed_commands``), so a stopped controller cannot
stall the simulation. With ``lockstep: false`` the plant free-runs
``steps_per_tick`` samples every ``tick`` seconds. Non-finite commands are
rejected and counted; the last valid command is held.
"""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock

from agb_msgs.msg import BearingState, DiscDisplacement, ImpactForce, RotorSpeed, SpeedCommand, ValveCommand
from agb_msgs.srv import TriggerImpact
from agb_plant_sim.plant import PlantSimulation
from agb_plant_sim.ros_common import load_node_params, run_node, stamp

#: reliable, keep-last-100: no sample of the loop is dropped in one process
LOOP_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        params = load_node_params(self, "plant")
        self.lockstep = self.declare_parameter("lockstep", True).value
        self.timeout = float(self.declare_parameter("command_timeout", 0.5).value)
        self.duration = float(self.declare_parameter("duration", 0.0).value)
        self.clock_every = int(self.declare_parameter("clock_every", 5).value)
        self.bearing_every = int(self.declare_parameter("bearing_every", 5).value)
        self.steps_per_tick = int(self.declare_parameter("steps_per_tick", 5).value)
        tick = float(self.declare_parameter("tick", 0.001).value)

        self.sim = PlantSimulation(params)
        self.get_logger().info(f"plant model {self.sim.model_name}, Ts = {self.sim.dt} s")
        self.dt = self.sim.dt
        self.u = np.zeros(2)
        self.impact: tuple[int, int, np.ndarray] | None = None   # (start step, n steps, peak)
        self.rejected_commands = 0
        self.missed_commands = 0
        self.done = False
        self._waiting_since = time.monotonic()

        self.pub_disp = self.create_publisher(DiscDisplacement, "displacement", LOOP_QOS)
        self.pub_speed = self.create_publisher(RotorSpeed, "speed", LOOP_QOS)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_bearing = self.create_publisher(BearingState, "bearing_state", LOOP_QOS)
        self.pub_force = self.create_publisher(ImpactForce, "impact_force", LOOP_QOS)
        self.create_subscription(ValveCommand, "valve_command", self._on_command, LOOP_QOS)
        self.create_subscription(SpeedCommand, "speed_command", self._on_speed, 10)
        self.create_subscription(ImpactForce, "impact", self._on_impact, 10)
        self.create_service(TriggerImpact, "trigger_impact", self._on_trigger)
        self.create_timer(tick, self._on_tick)
        self._publish()

    # -- inputs ------------------------------------------------------------
    def _on_command(self, msg: ValveCommand) -> None:
        u = np.array([msg.ux, msg.uy])
        if not np.all(np.isfinite(u)):
            self.rejected_commands += 1
            self.get_logger().warning(f"rejected non-finite valve command {u} "
                                      f"({self.rejected_commands} so far); holding {self.u}",
                                      throttle_duration_sec=1.0)
        else:
            self.u = u
        if self.lockstep and msg.step == self.sim.k:
            self._advance(1)

    def _on_speed(self, msg: SpeedCommand) -> None:
        try:
            self.sim.set_speed(msg.omega, msg.acceleration)
        except ValueError as exc:
            self.get_logger().warning(f"rejected speed command: {exc}")

    def _start_impact(self, fx: float, fy: float, duration: float) -> str | None:
        if not all(map(math.isfinite, (fx, fy, duration))) or duration <= 0:
            return f"impact needs finite forces and a positive duration, got ({fx}, {fy}, {duration})"
        n = max(1, int(round(duration / self.dt)))
        self.impact = (self.sim.k, n, np.array([fx, fy]))
        return None

    def _on_impact(self, msg: ImpactForce) -> None:
        # a single-sample force of the given size (for an external hammer model)
        err = self._start_impact(msg.fx, msg.fy, self.dt)
        if err:
            self.get_logger().warning(err)

    def _on_trigger(self, req, resp):
        err = self._start_impact(req.fx, req.fy, req.duration)
        resp.accepted = err is None
        resp.message = err or f"impact of ({req.fx}, {req.fy}) N over {req.duration} s at step {self.sim.k}"
        return resp

    # -- stepping ----------------------------------------------------------
    def _external_force(self) -> np.ndarray:
        if self.impact is None:
            return np.zeros(2)
        k0, n, peak = self.impact
        i = self.sim.k - k0
        if i >= n:
            self.impact = None
            return np.zeros(2)
        return peak * math.sin(math.pi * (i + 0.5) / n)     # half-sine hammer pulse

    def _advance(self, steps: int) -> None:
        for _ in range(steps):
            if self.done:
                return
            f = self._external_force()
            if self.impact is not None:
                self._publish_force(f)
            self.sim.step(self.u, f)
            self._publish()
            if self.duration and self.sim.k * self.dt >= self.duration:
                self.done = True
                self.get_logger().info(f"duration {self.duration} s reached at step {self.sim.k}")
        self._waiting_since = time.monotonic()

    def _on_tick(self) -> None:
        if not self.lockstep:
            self._advance(self.steps_per_tick)
        elif time.monotonic() - self._waiting_since > self.timeout and not self.done:
            self.missed_commands += 1
            self.get_logger().warning(f"no valve command for step {self.sim.k} within {self.timeout} s; "
                                      f"holding the last one ({self.missed_commands} missed)",
                                      throttle_duration_sec=1.0)
            self._advance(1)

    def _publish_force(self, f: np.ndarray) -> None:
        msg = ImpactForce(step=self.sim.k, fx=float(f[0]), fy=float(f[1]))
        msg.header.stamp = stamp(self.sim.k * self.dt)
        msg.header.frame_id = "disc"
        self.pub_force.publish(msg)

    def _publish(self) -> None:
        m = self.sim.measurement()
        t = stamp(m["step"] * self.dt)
        d = DiscDisplacement(step=m["step"], x=m["x"], y=m["y"])
        d.header.stamp = t
        d.header.frame_id = "disc"
        s = RotorSpeed(step=m["step"], omega=m["omega"], angle=m["angle"])
        s.header.stamp = t
        self.pub_speed.publish(s)
        self.pub_disp.publish(d)
        if self.clock_every > 0 and m["step"] % self.clock_every == 0:
            self.pub_clock.publish(Clock(clock=t))
        if self.bearing_every > 0 and m["step"] % self.bearing_every == 0:
            b = self.sim.bearing()
            if b is not None:
                msg = BearingState(step=m["step"], **b)
                msg.header.stamp = t
                msg.header.frame_id = "gas_bearing"
                self.pub_bearing.publish(msg)


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

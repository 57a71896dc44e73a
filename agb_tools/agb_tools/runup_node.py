"""``runup``: drive the rotor through a speed run-up over ROS 2.

The node publishes ``speed_command`` (agb_msgs/SpeedCommand) from the
simulated time carried by ``speed`` (agb_msgs/RotorSpeed): first the start
speed (reached at the drive's maximum rate), a dwell, then one ramp to the
end speed at the requested rate, and a hold. It sets ``done`` once the hold
has elapsed, and counts touchdowns seen in ``displacement``.

ROS parameters: ``start_rpm``, ``end_rpm``, ``rate_rpm_s``, ``dwell``,
``hold`` [s], ``limit`` [m] (displacement limit for the touchdown count).
"""
from __future__ import annotations

import math

from rclpy.node import Node

from agb_msgs.msg import DiscDisplacement, RotorSpeed, SpeedCommand
from agb_plant_sim.plant_node import LOOP_QOS
from agb_plant_sim.ros_common import run_node

RPM = 2 * math.pi / 60.0


def profile_duration(start_rpm: float, end_rpm: float, rate_rpm_s: float,
                     dwell: float, hold: float, spinup_rate: float) -> float:
    """Simulated seconds of a run-up: spin-up to the start speed at
    ``spinup_rate`` [rad/s²], dwell, ramp at ``rate_rpm_s``, hold."""
    if rate_rpm_s <= 0 or not math.isfinite(rate_rpm_s):
        raise ValueError(f"run-up rate must be positive, got {rate_rpm_s} rpm/s")
    if start_rpm < 0 or end_rpm < start_rpm:
        raise ValueError(f"run-up needs 0 <= start <= end, got {start_rpm} -> {end_rpm} rpm")
    return start_rpm * RPM / spinup_rate + dwell + (end_rpm - start_rpm) / rate_rpm_s + hold


class RunupNode(Node):
    def __init__(self, **kwargs):
        super().__init__("runup", **kwargs)
        self.start_rpm = float(self.declare_parameter("start_rpm", 1000.0).value)
        self.end_rpm = float(self.declare_parameter("end_rpm", 11000.0).value)
        self.rate = float(self.declare_parameter("rate_rpm_s", 4000.0).value)
        self.dwell = float(self.declare_parameter("dwell", 0.1).value)
        self.hold = float(self.declare_parameter("hold", 0.05).value)
        self.limit = float(self.declare_parameter("limit", 3.0e-5).value)
        profile_duration(self.start_rpm, self.end_rpm, self.rate, self.dwell, self.hold, 1.0)
        self.phase = "spinup"
        self.t_phase = 0.0
        self.done = False
        self.touchdowns = 0
        self.max_radius = 0.0
        self.pub = self.create_publisher(SpeedCommand, "speed_command", 10)
        self.create_subscription(RotorSpeed, "speed", self._on_speed, LOOP_QOS)
        self.create_subscription(DiscDisplacement, "displacement", self._on_disp, LOOP_QOS)
        self._command(self.start_rpm, 0.0)

    def _command(self, rpm: float, rate_rpm_s: float) -> None:
        self.pub.publish(SpeedCommand(omega=rpm * RPM, acceleration=rate_rpm_s * RPM))

    def _on_disp(self, msg: DiscDisplacement) -> None:
        r = math.hypot(msg.x, msg.y)
        self.max_radius = max(self.max_radius, r)
        if r > self.limit:
            self.touchdowns += 1

    def _on_speed(self, msg: RotorSpeed) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        rpm = msg.omega / RPM
        if self.phase == "spinup" and rpm >= self.start_rpm - 1e-6:
            self.phase, self.t_phase = "dwell", t
        elif self.phase == "dwell" and t - self.t_phase >= self.dwell:
            self.phase, self.t_phase = "ramp", t
            self._command(self.end_rpm, self.rate)
        elif self.phase == "ramp" and rpm >= self.end_rpm - 1e-6:
            self.phase, self.t_phase = "hold", t
        elif self.phase == "hold" and t - self.t_phase >= self.hold and not self.done:
            self.done = True
            self.get_logger().info(f"run-up finished at {rpm:.0f} rpm, t = {t:.3f} s")


def main(args=None) -> int:
    return run_node(RunupNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

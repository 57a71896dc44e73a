"""``runup``: drive the rotor through a speed run-up over ROS 2.

The node joins the session of the plant it hears (loop_link.py handshake),
then publishes ``speed_command`` (agb_msgs/SpeedCommand, transient-local: a
plant that is matched later still receives the current set-point) and
follows the simulated time carried by the plant's ``speed``
(agb_msgs/RotorSpeed): first the start speed (reached at the drive's
maximum rate), a dwell, then one ramp to the end speed at the requested
rate, and a hold. The ramp is scheduled, not commanded when the dwell ends:
on the speed sample that enters the dwell (time t_d) the node publishes the
ramp's command with ``start_time`` = t_d + dwell, and the plant starts the
ramp at that step whatever this node's delay (plant_node: scheduled speed
commands), as long as the command reaches the plant within the dwell; so a
run-up whose nodes are in separate processes follows the same profile, step
for step, as one in a single process (issue 10). The phases (spinup, dwell,
ramp, hold, done) follow the speed samples on integer ns, as the plant
counts its steps. It sets ``done`` once the hold has elapsed, and counts
touchdowns seen in ``displacement``. It follows ``bearing_state``
(agb_msgs/BearingState) for the sleeve contact of plants with a touchdown
model (fe_nonlinear): contact events and the peak contact force of the run,
and with ``on_contact: abort`` it reacts to the first contact as a rig
operator would, commanding the speed down to 0 at the drive's rate and
ending the run (``aborted``). A new plant session (the plant
restarted) starts the profile again. Messages from outside the run are
dropped and counted.

ROS parameters (typed, ranges checked at start-up: a bad value is one line
and exit status 2): ``start_rpm``, ``end_rpm``, ``rate_rpm_s``, ``dwell``,
``hold`` [s], ``limit`` [m] (displacement limit for the touchdown count),
``on_contact`` (continue | abort).
"""
from __future__ import annotations

import math
import struct

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from agb_common.diagnostics import ERROR, WARN, Check, Diagnostics
from agb_common.loop_codec import codec
from agb_common.loop_link import LoopLink
from agb_common.params import ParamError
from agb_common.qos import COMMAND_PUB, STREAM_SUB
from agb_common.ros_common import Spec, declare_params, run_node
from agb_msgs.msg import BearingState, DiscDisplacement, RotorSpeed, SpeedCommand

RPM = 2 * math.pi / 60.0
#: raw CDR of the loop topics (issue 10: agb_common/loop_codec.py)
_DISP, _SPEED, _BEARING = codec("DiscDisplacement"), codec("RotorSpeed"), codec("BearingState")
_QDD = struct.Struct("<Qdd")
_STAMP = struct.Struct("<iI")

#: the rig's turbine runs to 12,000 rpm (thesis sec. 2.1); 1e5 rpm leaves room for other plants
_SPEED_WHY = "a speed; the rig's turbine runs to 12,000 rpm (thesis sec. 2.1), 1e5 rpm leaves room for other plants"
PARAMS = [
    Spec("start_rpm", 1000.0, "start speed", unit="rpm", lo=0.0, hi=1e5, why=_SPEED_WHY),
    Spec("end_rpm", 11000.0, "end speed", unit="rpm", lo=0.0, hi=1e5, why=_SPEED_WHY),
    Spec("rate_rpm_s", 4000.0, "ramp rate", unit="rpm/s", lo=0.0, lo_open=True, hi=1e6,
         why="a ramp that moves; 1e6 rpm/s reaches any speed in 0.1 s (chosen)"),
    Spec("dwell", 0.1, "time at the start speed before the ramp", unit="s", lo=0.0, hi=1e4,
         why="a duration (chosen bound)"),
    Spec("hold", 0.05, "time at the end speed", unit="s", lo=0.0, hi=1e4, why="a duration (chosen bound)"),
    Spec("limit", 3.0e-5, "displacement limit for the touchdown count", unit="m", lo=0.0, lo_open=True, hi=1.0,
         why="a distance; 1 m is no rotor's motion (chosen)"),
    Spec("on_contact", "continue", "sleeve contact reported in bearing_state: continue the run-up, or abort "
         "(speed to 0, run ended)", choices=("continue", "abort")),
]


#: the run-up's health on /diagnostics (diagnostics.py)
DIAGNOSTICS = [
    Check("touchdown_samples", ERROR, "samples beyond the displacement limit (touchdown)"),
    Check("foreign_messages", WARN, "foreign messages"),
    Check("contact_events", ERROR, "sleeve contacts (bearing_state)"),
    Check("aborted", ERROR, "run-up aborted on sleeve contact", kind="state"),
]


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
        v = declare_params(self, PARAMS)
        self.start_rpm, self.end_rpm, self.rate = v["start_rpm"], v["end_rpm"], v["rate_rpm_s"]
        self.dwell, self.hold, self.limit = v["dwell"], v["hold"], v["limit"]
        self.on_contact = v["on_contact"]
        if self.end_rpm < self.start_rpm:
            raise ParamError(f"node {self.get_fully_qualified_name()}", "parameter end_rpm",
                             f"must be >= start_rpm ({self.start_rpm:g}), got {self.end_rpm:g}")
        self.done = False
        self.touchdowns = 0
        self.max_radius = 0.0
        self._dwell_ns, self._hold_ns = round(self.dwell * 1e9), round(self.hold * 1e9)
        self._reset_profile()
        self.pub = self.create_publisher(SpeedCommand, "speed_command", COMMAND_PUB)
        # the loop topics as raw CDR (issue 10), decoded with loop_codec and checked from the bytes
        self.create_subscription(RotorSpeed, "speed", self._on_speed_raw, STREAM_SUB, raw=True)
        self.create_subscription(DiscDisplacement, "displacement", self._on_disp_raw, STREAM_SUB, raw=True)
        self.create_subscription(BearingState, "bearing_state", self._on_bearing_raw, STREAM_SUB, raw=True)
        self.link = LoopLink(self, "runup", upstream_role="plant", outputs=[(self.pub, ("plant",))])
        self._accept_speed = self.link.cdr_input("speed", "RotorSpeed")
        self._accept_disp = self.link.cdr_input("displacement", "DiscDisplacement")
        self._accept_bearing = self.link.cdr_input("bearing_state", "BearingState")
        self.link.on_session = self._on_session
        self.create_timer(0.05, self._handshake)
        self.diagnostics = Diagnostics(self, "runup", self.health, DIAGNOSTICS)

    def health(self) -> dict:
        """Counters and states reported on /diagnostics."""
        return {"phase": self.phase, "done": self.done, "touchdown_samples": self.touchdowns,
                "max_radius_m": self.max_radius, "foreign_messages": self.link.foreign,
                "contact_events": self.contact_events, "contact_peak_n": self.contact_peak,
                "aborted": self.aborted is not None}

    def _reset_profile(self) -> None:
        self._t_ns = 0                      # simulated time of the last speed sample [ns]
        self.phase = "spinup"
        self._rpm = 0.0
        self._phase_ns = 0                  # [ns] start of the current phase, as the samples' stamps
        self.done = False
        self.touchdowns = 0
        self.max_radius = 0.0
        self.contact_events = 0             # contacts begun (plant's count, bearing_state)
        self.contact_peak = 0.0             # [N] largest normal contact force seen
        self.contact_samples = 0            # bearing_state messages in contact
        self.aborted = None                 # (t [s], rpm) of the abort on contact

    @property
    def t_phase(self) -> float:
        """[s] simulated time the current phase began."""
        return self._phase_ns * 1e-9

    def _on_session(self, old: int, new: int) -> None:
        if old:
            self.get_logger().info(f"new plant session {new:016x}: run-up starts again")
        self._reset_profile()
        self._command(self.start_rpm, 0.0)

    def _handshake(self) -> None:
        link = self.link
        if not link.session or not link.upstream:
            link.announce("waiting", "a plant (session)")
        else:
            w = link.outputs_ready()
            link.announce("done" if self.done else ("waiting" if w else "ready"), w)

    def _command(self, rpm: float, rate_rpm_s: float, start_ns: int = 0) -> None:
        # stamped with the simulated time it is issued at (the replay guard of a keyed loop
        # orders a sender's messages by stamp); start_ns: the simulated time [ns] from which
        # the plant applies it (0: at once)
        cmd = SpeedCommand(omega=rpm * RPM, acceleration=rate_rpm_s * RPM, tag=self.link.tag)
        cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(self._t_ns, 1_000_000_000)
        cmd.start_time.sec, cmd.start_time.nanosec = divmod(start_ns, 1_000_000_000)
        self.link.publish(self.pub, cmd)

    @property
    def foreign(self) -> int:
        return self.link.foreign

    def _on_disp(self, msg: DiscDisplacement) -> None:
        """A displacement as a message object (the raw path does the work)."""
        self._on_disp_raw(_DISP.from_message(msg))

    def _on_disp_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":                # not plain little-endian CDR: through rclpy
            raw = _DISP.from_message(deserialize_message(raw, DiscDisplacement))
        if not self._accept_disp(raw):
            return
        _, x, y = _QDD.unpack_from(raw, _DISP.body_offset(raw))
        r = math.hypot(x, y)
        self.max_radius = max(self.max_radius, r)
        if r > self.limit:
            self.touchdowns += 1
            if self.touchdowns == 1:
                self.diagnostics.update()

    def _on_bearing(self, msg: BearingState) -> None:
        """A bearing state as a message object (the raw path does the work)."""
        self._on_bearing_raw(_BEARING.from_message(msg))

    def _on_bearing_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":
            raw = _BEARING.from_message(deserialize_message(raw, BearingState))
        if not self._accept_bearing(raw):
            return
        # sec, ns, frame, step, ex, ey, fx, fy, ratio, touchdown, contact, force, friction, peak, events, tag
        sec, ns, _, _, _, _, _, _, _, _, contact, force, _, peak, events = _BEARING.decode(raw)[:15]
        self.contact_events = max(self.contact_events, int(events))
        self.contact_peak = max(self.contact_peak, float(peak), float(force))
        touching = bool(contact) or events > 0
        self.contact_samples += bool(contact)
        if touching and self.on_contact == "abort" and self.aborted is None:
            t = sec + 1e-9 * ns
            rpm = self._rpm
            self.aborted = (t, rpm)
            self.phase = "aborted"
            self._command(0.0, 0.0)                 # 0 rpm at the drive's maximum rate
            self.get_logger().warning(f"sleeve contact at t = {t:.4f} s, {rpm:.0f} rpm: run-up aborted, "
                                      f"speed commanded to 0")
            self.done = True
            self.link.announce("done")

    def _on_speed(self, msg: RotorSpeed) -> None:
        """A speed as a message object (the raw path does the work)."""
        self._on_speed_raw(_SPEED.from_message(msg))

    def _on_speed_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":
            raw = _SPEED.from_message(deserialize_message(raw, RotorSpeed))
        if not self._accept_speed(raw):
            return
        sec, ns = _STAMP.unpack_from(raw, 4)
        omega = _QDD.unpack_from(raw, _SPEED.body_offset(raw))[1]
        t_ns = self._t_ns = sec * 1_000_000_000 + ns
        t = sec + 1e-9 * ns
        rpm = self._rpm = omega / RPM
        if self.phase == "spinup" and rpm >= self.start_rpm - 1e-6:
            self.phase, self._phase_ns = "dwell", t_ns
            # the ramp, scheduled now for the end of the dwell: the plant starts it at that
            # step however late this node runs (as long as the command arrives within the dwell)
            self._command(self.end_rpm, self.rate, t_ns + self._dwell_ns)
        elif self.phase == "dwell" and t_ns - self._phase_ns >= self._dwell_ns:
            self.phase, self._phase_ns = "ramp", t_ns
        elif self.phase == "ramp" and rpm >= self.end_rpm - 1e-6:
            self.phase, self._phase_ns = "hold", t_ns
        elif self.phase == "hold" and t_ns - self._phase_ns >= self._hold_ns and not self.done:
            self.done = True
            self.link.announce("done")
            self.get_logger().info(f"run-up finished at {rpm:.0f} rpm, t = {t:.3f} s")


def main(args=None) -> int:
    return run_node(RunupNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

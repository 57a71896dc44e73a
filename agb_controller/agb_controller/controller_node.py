"""``controller_node``: the active bearing controller over ROS 2.

* subscribes ``displacement`` (agb_msgs/DiscDisplacement) of its paired
  plant and ``plant_status`` (agb_msgs/PlantStatus);
* publishes ``valve_command`` (agb_msgs/ValveCommand) answering each
  measurement with the same step index, and ``controller_status``
  (agb_msgs/ControllerStatus) every ``status_every`` measurements and
  whenever the watchdog trips or clears or a call or parameter change is refused;
* service ``set_mode`` (agb_msgs/SetControllerMode): off | p | pid | lqr |
  pid_retuned | lqr_scheduled; the ROS parameter ``mode`` does the same
  (``ros2 param set``, ``set_parameters``). A switch is bumpless: the new
  controller starts from the last command (``bumpless`` of pid.py / lqr.py).
  Served only for the paired run-up node or a sender in ``allowed_callers``;
  with a loop key only for requests signed with it, and the parameter is then
  read-only from outside (loop_link.CallGuard, README threat model);
* subscribes ``speed`` (agb_msgs/RotorSpeed) of its plant once a mode that uses
  it is in force: the measured speed schedules ``lqr_scheduled``
  (scheduled_lqr.py); the other modes do not read it, and a subscription is a
  delivery per step (issue 10), so none is made for them (made at the switch to
  ``lqr_scheduled``, kept after).

A measurement of a new step updates the controller; one of the step already
answered (a duplicate) is answered again with the same command, without a
second update; an older one is dropped and counted (stale). A non-finite
measurement is rejected (counted) and answered with the previous command so
a lock-stepped plant keeps going. Messages from outside the run are dropped
and counted (loop_link.py).

Watchdog (``watchdog`` of controller.yaml, wall time): no valid measurement
for that long -> ``watchdog_tripped`` in the status (the plant holds its
inputs and goes to the bias on its own side). When the plant reports its
valve input lost (``plant_status`` degraded while this controller keeps
answering: the valve node is missing or dead), the watchdog trips
``actuator_lost``: the controller state is reset and the output held at 0 V
(the bias) until the plant runs lock-stepped again, so no integral winds up
against an actuator that does not act.
"""
from __future__ import annotations

import math
import struct
import time
from functools import partial

import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from agb_common.diagnostics import ERROR, WARN, Check, Diagnostics
from agb_common.loop_codec import ENCAPSULATION, codec, frame_end
from agb_common.loop_link import CallGuard, LoopLink
from agb_common.qos import STATE_PUB, STATE_SUB, STREAM_PUB, STREAM_SUB
from agb_common.ros_common import Spec, declare_params, enum_values, load_node_params, run_node
from agb_controller.pid import MODES, build_controller
from agb_msgs.msg import ControllerStatus, DiscDisplacement, PlantStatus, RotorSpeed, ValveCommand
from agb_msgs.srv import SetControllerMode

_U32 = 2**32 - 1
#: raw CDR of the loop topics (issue 10: agb_common/loop_codec.py)
_DISP, _SPEED, _CMD = codec("DiscDisplacement"), codec("RotorSpeed"), codec("ValveCommand")
_QDD = struct.Struct("<Qdd")
_CMD_BODY = struct.Struct("<QddQQQ")             # ValveCommand after its header: step, ux, uy, tag
_ZEROS = bytes(8)


#: the controller's health on /diagnostics (diagnostics.py)
DIAGNOSTICS = [
    Check("rejected_measurements", WARN, "rejected measurements"),
    Check("foreign_messages", WARN, "foreign messages"),
    Check("refused_calls", WARN, "refused calls"),
    Check("saturated", WARN, "output on the limit", kind="state"),
    Check("watchdog_tripped", ERROR, "watchdog tripped: no valid measurement", kind="state"),
    Check("actuator_lost", ERROR, "actuator lost: output held at the bias", kind="state"),
]


class ControllerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        self.last_refusal = ""
        # every controller.yaml value is a ROS parameter (pid.kp, watchdog, ...); these change at run time
        runtime = {f"{sec}.{g}": partial(self._set_gain, sec, g) for sec in ("pid", "pid_retuned")
                   for g in ("kp", "ki", "kd")}
        runtime["p.kp"] = partial(self._set_gain, "p", "kp")
        runtime["watchdog"] = self._set_watchdog
        # units and ranges (gains, watchdog) from controller.yaml's [unit] {range: reason} tags
        self.params = load_node_params(self, "controller", runtime=runtime, exclude=("mode",))
        self.watchdog = self.params.float("watchdog", positive=True)
        self.reference = np.array(self.params.floats("reference", 2))
        self.mode = ""
        self.u = np.zeros(2)
        self.omega = float("nan")            # last measured speed [rad/s]
        self._speed_sub = None               # the speed subscription, once a mode needs it
        self.e_last = None                   # last error the controller was given
        v = declare_params(self, [
            Spec("mode", self.params.str("mode", choices=MODES), "controller mode (default: controller.yaml)",
                 choices=enum_values(SetControllerMode.Request, "MODE"), runtime="_set_mode"),
            Spec("status_every", 250, "publish controller_status every this many measurements (0: only on "
                 "watchdog changes)", unit="-", lo=0, hi=10**6, runtime="_set_status_every",
                 why="a count of measurements; 1e6 = 200 s at 5 kHz (chosen)")])
        self._set_mode(v["mode"])
        self.status_every = v["status_every"]
        self.rejected = self.duplicates = self.stale = self.refused = 0
        self.count = 0
        self.last_step = -1
        self._last_raw: bytes | None = None       # the last measurement answered (its header: the status')
        self._last_cmd: bytes | None = None
        self.last_seen = time.monotonic()
        self.tripped = False
        self.actuator_lost = False
        self.pub_cmd = self.create_publisher(ValveCommand, "valve_command", STREAM_PUB)
        self.pub_status = self.create_publisher(ControllerStatus, "controller_status", STATE_PUB)
        # the loop topics as raw CDR (issue 10), decoded with loop_codec and checked from the bytes
        self.create_subscription(DiscDisplacement, "displacement", self._on_measurement_raw, STREAM_SUB, raw=True)
        self.create_subscription(PlantStatus, "plant_status", self._on_plant_status, STATE_SUB)
        self.create_service(SetControllerMode, "set_mode", self._on_set_mode)
        self.link = LoopLink(self, "controller", upstream_role="plant",
                             outputs=[(self.pub_cmd, ("valve", "plant"))])
        self.link.on_session = self._on_session
        self._accept_disp = self.link.cdr_input("displacement", "DiscDisplacement")
        self._accept_speed = self.link.cdr_input("speed", "RotorSpeed")
        self._send_cmd = self.link.cdr_output(self.pub_cmd, "ValveCommand")
        # set_mode: the paired run-up node, an allowed caller, or with a loop key a key holder
        self.calls = CallGuard(self, session=lambda: self.link.session,
                               trusted=lambda: [p.sender for p in self.link.peers_in_session("runup")],
                               auth=self.link.auth, guard=self.link.guard)
        # a refused `ros2 param set` of a keyed loop is in the next status at once (the periodic
        # one may not come before the run ends)
        self.calls.on_refused = self._publish_status
        self.create_timer(min(self.watchdog / 2, 0.05), self._on_timer)
        self.diagnostics = Diagnostics(self, "controller", self.health, DIAGNOSTICS)

    def health(self) -> dict:
        """Counters and states reported on /diagnostics."""
        return {"mode": self.mode, "step": max(self.last_step, 0), "measurements": self.count,
                "rejected_measurements": self.rejected, "duplicate_measurements": self.duplicates,
                "stale_measurements": self.stale, "foreign_messages": self.link.foreign,
                "refused_calls": self.refused + (self.calls.refused if hasattr(self, "calls") else 0),
                "saturated": bool(any(self.ctrl.saturated)),
                "watchdog_tripped": self.tripped, "actuator_lost": self.actuator_lost,
                "last_refusal": self.last_refusal}

    # -- parameters and mode ---------------------------------------------------
    def _set_mode(self, mode: str) -> None:
        ctrl = build_controller(mode, self.params)   # raises ValueError for unknown modes
        if hasattr(ctrl, "set_speed"):
            ctrl.set_speed(self.omega)
        if hasattr(ctrl, "bumpless") and np.any(np.asarray(self.u) != 0):
            # bumpless switch: start from the last command
            ctrl.bumpless(np.asarray(self.u, float), None if self.e_last is None else np.asarray(self.e_last, float))
        self.ctrl, self.mode = ctrl, mode
        self._follow_speed()

    def _follow_speed(self) -> None:
        """Subscribe ``speed`` once the controller in force is scheduled by it."""
        if self._speed_sub is None and hasattr(self.ctrl, "set_speed"):
            self._speed_sub = self.create_subscription(RotorSpeed, "speed", self._on_speed_raw, STREAM_SUB,
                                                       raw=True)

    def _on_speed(self, msg: RotorSpeed) -> None:
        """A speed as a message object (the raw path does the work)."""
        self._on_speed_raw(_SPEED.from_message(msg))

    def _on_speed_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":                # not plain little-endian CDR: through rclpy
            raw = _SPEED.from_message(deserialize_message(raw, RotorSpeed))
        if not self._accept_speed(raw):
            return
        self.omega = _QDD.unpack_from(raw, _SPEED.body_offset(raw))[1]
        set_speed = getattr(self.ctrl, "set_speed", None)
        if set_speed is not None:
            set_speed(self.omega)

    @property
    def last_header(self):
        """The header of the last measurement answered (None before the first)."""
        if self._last_raw is None:
            return None
        from std_msgs.msg import Header
        sec, ns, frame = _DISP.decode(self._last_raw)[:3]
        h = Header(frame_id=frame)
        h.stamp.sec, h.stamp.nanosec = sec, ns
        return h

    def _set_status_every(self, n: int) -> None:
        self.status_every = n

    def _set_gain(self, section: str, gain: str, value: list) -> None:
        """A runtime change of ``section.gain`` (both channels): the running
        controller takes it in place (its integral and filter states kept)
        when it is the mode in force; a later mode change uses it too."""
        self.params = self.params.with_overrides({f"{section}.{gain}": list(value)})
        if self.mode == section and hasattr(self.ctrl, gain):
            setattr(self.ctrl, gain, np.asarray(value, float))
        self.get_logger().info(f"{section}.{gain} -> {list(value)}")

    def _set_watchdog(self, value: float) -> None:
        self.watchdog = value

    def on_parameter_refused(self, reason: str) -> None:
        """A refused parameter change (ros_common.declare_params): counted, on /diagnostics."""
        self.refused += 1
        self.last_refusal = reason
        self.get_logger().warning(f"refused parameter change: {reason}")
        diag = getattr(self, "diagnostics", None)
        if diag is not None:
            diag.update()

    def _on_set_mode(self, req, resp):
        resp.previous_mode = self.mode
        why = self.calls.check(req, "set_mode")
        if why:
            resp.success, resp.message = False, f"refused: {why}"
            self._publish_status()
            return resp
        from rclpy.parameter import Parameter
        with self.calls.internal():
            res = self.set_parameters([Parameter("mode", value=req.mode)])[0]
        resp.success = res.successful
        resp.message = f"mode {req.mode}" if res.successful else res.reason
        if res.successful:
            self.get_logger().info(f"controller mode {resp.previous_mode} -> {req.mode}")
        return resp                   # a refusal is counted by on_parameter_refused

    # -- loop -------------------------------------------------------------------
    def _on_session(self, old: int, new: int) -> None:
        self.ctrl.reset()
        self.u = np.zeros(2)
        self.last_step = -1
        self._last_cmd = None
        self._last_raw = None
        self.actuator_lost = False
        if old:
            self.get_logger().info(f"new session {new:016x}: controller state reset")

    @property
    def foreign(self) -> int:
        return self.link.foreign

    def _on_measurement(self, msg: DiscDisplacement) -> None:
        """A measurement as a message object (the raw path does the work)."""
        self._on_measurement_raw(_DISP.from_message(msg))

    def _on_measurement_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":                # not plain little-endian CDR: through rclpy
            raw = _DISP.from_message(deserialize_message(raw, DiscDisplacement))
        if not self._accept_disp(raw):
            return
        off = _DISP.body_offset(raw)
        k, x, yy = _QDD.unpack_from(raw, off)
        if k <= self.last_step:
            if k == self.last_step and self._last_cmd is not None:
                self.duplicates += 1
                self._send_cmd(self._last_cmd)
            else:
                self.stale += 1
                self.get_logger().warning(f"dropped a measurement of step {k} (already at {self.last_step}; "
                                          f"{self.stale} stale so far)", throttle_duration_sec=1.0)
            return
        if not (math.isfinite(x) and math.isfinite(yy)):
            y = np.array([x, yy])
            self.rejected += 1
            self.diagnostics.update()
            self.get_logger().warning(f"rejected non-finite measurement {y}", throttle_duration_sec=1.0)
        elif self.actuator_lost:
            self.u = np.zeros(2)
            self.last_seen = time.monotonic()
        else:
            faults = self.ctrl.rejected + self.ctrl.resets      # the core's own input checks
            r = self.reference
            self.e_last = ex, ey = float(r[0]) - x, float(r[1]) - yy     # = reference - y, on floats
            update2 = getattr(self.ctrl, "update2", None)
            self.u = update2(ex, ey) if update2 is not None else self.ctrl.update(np.array(self.e_last))
            if self.ctrl.rejected + self.ctrl.resets != faults:
                self.rejected += 1
                self.diagnostics.update()
                self.get_logger().warning(self.ctrl.last_fault, throttle_duration_sec=1.0)
            else:
                self.last_seen = time.monotonic()
                if self.tripped:
                    self.tripped = False
                    self._publish_status()
        # the command: the measurement's header (stamp, frame_id; padding zeroed), then step, ux, uy, tag
        tag = self.link.tag
        fe = frame_end(raw)                         # end of the header's frame_id string
        cmd = (ENCAPSULATION + raw[4:fe] + _ZEROS[:off - fe]
               + _CMD_BODY.pack(k, float(self.u[0]), float(self.u[1]), tag.sender, tag.session, 0))
        self._send_cmd(cmd)
        self._last_cmd = cmd
        self.last_step, self._last_raw = k, raw
        self.count += 1
        if self.status_every > 0 and self.count % self.status_every == 0:
            self._publish_status()

    def _on_plant_status(self, msg: PlantStatus) -> None:
        if msg.tag.session != self.link.session or msg.tag.sender != self.link.upstream or not self.link.session:
            return                        # another plant's status: not ours to act on
        if not self.link.verify(msg, "plant_status"):
            return                        # a forged or replayed status (keyed loop): counted
        lost = msg.state == "degraded"
        if lost != self.actuator_lost:
            self.actuator_lost = lost
            if lost:
                self.ctrl.reset()
                self.get_logger().warning(
                    f"plant reports its loop input lost at step {msg.step} "
                    f"({msg.missed_inputs} steps missed): output held at the bias, state reset")
            else:
                self.get_logger().info(f"plant lock-stepped again at step {msg.step}")
            self._publish_status()

    def _on_timer(self) -> None:
        link = self.link
        if not link.session or not link.upstream:
            link.announce("waiting", "a plant (session)")
        else:
            w = link.outputs_ready()
            link.announce("waiting" if w else "ready", w)
        if self.count == 0:
            return          # armed by the first measurement: no alarm while the plant starts
        if time.monotonic() - self.last_seen > self.watchdog and not self.tripped:
            self.tripped = True
            self.get_logger().warning(f"no valid measurement for {self.watchdog} s")
            self._publish_status()

    def _publish_status(self) -> None:
        st = ControllerStatus(step=max(self.last_step, 0), mode=self.mode,
                              saturated_x=bool(self.ctrl.saturated[0]),
                              saturated_y=bool(self.ctrl.saturated[1]),
                              watchdog_tripped=self.tripped, actuator_lost=self.actuator_lost,
                              measurement_age=time.monotonic() - self.last_seen,
                              rejected_measurements=min(self.rejected, _U32),
                              duplicate_measurements=min(self.duplicates, _U32),
                              stale_measurements=min(self.stale, _U32),
                              foreign_messages=min(self.link.foreign, _U32),
                              refused_calls=min(self.refused + self.calls.refused, _U32), tag=self.link.tag)
        if self.last_header is not None:
            st.header = self.last_header
        self.link.publish(self.pub_status, st)
        self.diagnostics.update()


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

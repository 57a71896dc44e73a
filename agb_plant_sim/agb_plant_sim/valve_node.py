"""ROS 2 node for the four piezo injector valves, a hop of the closed loop.

plant -> ``displacement`` -> controller -> ``valve_command`` -> **valve node**
-> ``valve_state`` -> plant. The node answers every command of its paired
controller with one ``valve_state`` (agb_msgs/ValveState): the command is
applied for ``node.steps_per_command`` local-loop samples of
``pd.sample_time`` (default 1 × 0.2 ms, the controller's rate) and the state
at the end of that interval is published with the command's ``step`` and
header (stamp and frame copied; the node clock is used if the stamp is
zero). The plant takes ``effective_voltage`` (10 V × extension / travel per
injector: what the bearing's Cd(u) sees) for the step the command answers.

The valve model is ``kind`` of valve.yaml: ``piezo`` (hysteresis and local
PD loop, :class:`agb_plant_sim.piezo_valve.FourValves`) or ``ideal``.
A run gives the node exactly the valve parameters of its plant model
(:func:`agb_plant_sim.plant.valve_overrides`), so the loop through this node
and the plant's in-process valve stage give the same trajectory.

Per step: a command for a new step is applied; one for the step already
answered (a duplicate) is answered again with the same state, the model not
stepped again; an older one is dropped (``stale_commands``). Non-finite
ux/uy reject the command (warning, throttled; ``rejected_commands``; the last
valid command is held and a state is still published). Out-of-range commands
are clamped per stack and flagged in ``saturated``. Commands from anyone but
the paired controller of the run's session are dropped and counted
(``foreign_messages``; loop_link.py). Topic names are relative.

Parameters: ``params_file`` (default ``"valve"``) and ``overrides``
(``KEY=VALUE`` strings applied on top).
"""
from __future__ import annotations

import struct

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from agb_common.diagnostics import WARN, Check, Diagnostics
from agb_common.loop_codec import ENCAPSULATION, codec, frame_end
from agb_common.loop_link import LoopLink
from agb_common.qos import STREAM_PUB, STREAM_SUB
from agb_common.ros_common import load_node_params, run_node
from agb_msgs.msg import ValveCommand, ValveState
from agb_plant_sim.piezo_valve import build_valves

__all__ = ["ValveNode", "main"]

#: raw CDR of the loop topics (issue 10: agb_common/loop_codec.py)
_CMD, _STATE = codec("ValveCommand"), codec("ValveState")
_QDD = struct.Struct("<Qdd")
_STEP = struct.Struct("<Q")
_TAIL = struct.Struct("<3IQQQ")          # ValveState after saturated: counters, tag
_STAMP = struct.Struct("<iI")
_ZEROS = bytes(8)
_NO_SAT = bytes(4)                       # saturated: four False
_U32 = 2**32 - 1


#: the valve node's health on /diagnostics (diagnostics.py)
DIAGNOSTICS = [
    Check("rejected_commands", WARN, "rejected commands"),
    Check("foreign_messages", WARN, "foreign messages"),
    Check("saturated", WARN, "a stack on its voltage limit", kind="state"),
]


class ValveNode(Node):
    """Valve simulation node; ``**kwargs`` go to :class:`rclpy.node.Node`."""

    def __init__(self, node_name: str = "valve", **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = load_node_params(self, "valve")
        self.valves = build_valves(self.params)
        self.pub = self.create_publisher(ValveState, "valve_state", STREAM_PUB)
        # raw CDR in and out (issue 10), decoded with loop_codec and checked from the bytes
        self.sub = self.create_subscription(ValveCommand, "valve_command", self._on_command_raw, STREAM_SUB,
                                            raw=True)
        self.link = LoopLink(self, "valve", upstream_role="controller", outputs=[(self.pub, ("plant",))])
        self._accept = self.link.cdr_input("valve_command", "ValveCommand")
        self._send = self.link.cdr_output(self.pub, "ValveState")
        self.link.on_session = self._on_session
        self.commands_received = 0
        self.duplicates = 0
        self.stale = 0
        self.last_step = -1
        self._last_out: bytes | None = None       # the last state sent (raw CDR, unsigned)
        self.create_timer(0.05, self._handshake)
        self._rejected = 0
        self._saturated = False
        self.diagnostics = Diagnostics(self, "valves", self.health, DIAGNOSTICS)
        kind = self.params.str("kind")
        self.get_logger().info(
            f"valve node: {self.params.source}, {kind} valves"
            + (f", local PD {'on' if self.valves.prm.pd_enabled else 'off'} at "
               f"{1.0 / self.valves.prm.sample_time:.0f} Hz, "
               f"{self.valves.steps_per_command} sample(s) per command" if kind == "piezo" else ""))

    def _on_session(self, old: int, new: int) -> None:
        # a new run (the plant restarted): fresh valves, steps count from 0 again
        self.valves.reset()
        self.last_step = -1
        self._last_out = None
        if old:
            self.get_logger().info(f"new session {new:016x}: valves reset")

    def _handshake(self) -> None:
        link = self.link
        if not link.session:
            link.announce("waiting", "a plant (session)")
        elif not link.upstream:
            link.announce("waiting", "a controller")
        else:
            w = link.outputs_ready()
            link.announce("waiting" if w else "ready", w)

    def health(self) -> dict:
        """Counters and states reported on /diagnostics."""
        return {"step": max(self.last_step, 0), "commands": self.commands_received,
                "rejected_commands": self._rejected, "duplicate_commands": self.duplicates,
                "stale_commands": self.stale, "foreign_messages": self.link.foreign,
                "saturated": self._saturated}

    @property
    def foreign(self) -> int:
        return self.link.foreign

    def _on_command(self, msg: ValveCommand) -> None:
        """A command as a message object (the raw path does the work)."""
        self._on_command_raw(_CMD.from_message(msg))

    def _on_command_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":                # not plain little-endian CDR: through rclpy
            raw = _CMD.from_message(deserialize_message(raw, ValveCommand))
        if not self._accept(raw):
            return
        self.commands_received += 1
        off = _CMD.body_offset(raw)
        k, ux, uy = _QDD.unpack_from(raw, off)
        if k <= self.last_step:
            if k == self.last_step and self._last_out is not None:
                self.duplicates += 1                  # answered again, model not stepped twice
                self._send(self._last_out)
            else:
                self.stale += 1
                self.get_logger().warning(f"dropped a command for step {k} (already at {self.last_step}; "
                                          f"{self.stale} stale so far)", throttle_duration_sec=1.0)
            return
        arrays, sat, rejected, ux_used, uy_used = self.valves.step_bytes(ux, uy)
        n_rejected = self.valves.rejected_commands
        self._rejected = n_rejected
        self._saturated = sat != _NO_SAT
        if rejected:
            self.diagnostics.update()
            self.get_logger().warning(
                f"rejected non-finite valve command (ux={ux}, uy={uy}) at step "
                f"{k}; holding ux={ux_used:g}, uy={uy_used:g} "
                f"({n_rejected} rejected so far)",
                throttle_duration_sec=1.0)
        # the state: the command's header (its stamp, or the node clock's for a zero stamp; its
        # frame_id), then step, the six arrays, saturated, counters, tag (loop_codec's layout)
        fe = frame_end(raw)
        if raw[4:12] == _ZEROS:
            now = self.get_clock().now().nanoseconds
            head = ENCAPSULATION + _STAMP.pack(*divmod(now, 1_000_000_000)) + raw[12:fe]
        else:
            head = ENCAPSULATION + raw[4:fe]
        tag = self.link.tag
        out = b"".join((head, _ZEROS[:off - fe], _STEP.pack(k), arrays, sat,
                        _TAIL.pack(min(n_rejected, _U32), min(self.stale, _U32),
                                   min(self.link.foreign, _U32), tag.sender, tag.session, 0)))
        self.last_step = k
        self._last_out = out
        self._send(out)


def main(args=None) -> int:
    return run_node(ValveNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

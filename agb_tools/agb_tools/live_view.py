"""Live view of a run-up in Foxglove (``agb runup --live``), over the Foxglove
WebSocket protocol with the ``foxglove-sdk`` package (opt-in: ``agb[live]``).

:class:`LiveView` is a node of the run (same executor) that forwards the
loop's topics as they are recorded — the CDR bytes with their ``ros2msg``
definitions, so Foxglove decodes them as it decodes a ROS 2 bridge —
decimated to ``every`` samples (the loop runs at 5 kHz; a plot needs far
less), stamped with the simulated time, plus one derived JSON channel:

* ``<ns>/live/envelope`` — per window of ``window`` steps: speed [rpm], the
  peak radial disc displacement in the window [µm], the valve commands' peak
  |ux|, |uy| [V] (:class:`EnvelopeWindow`, the same peak-per-window that
  ``agb analyze`` plots against speed, cf. J4 Fig. 9).

The layout ``config/foxglove_layout.json`` (Foxglove: Layouts -> Import)
has the envelope (peak against rpm), the orbit (disc y against x) and the
valve plots (commands and effective voltages against time), for the
namespace ``/agb``. The server listens on ``127.0.0.1`` only, as the run's
DDS traffic does by default (README threat model).
"""
from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["EnvelopeWindow", "LiveView", "LiveServer", "LAYOUT", "FORWARDED"]

LAYOUT = Path(__file__).resolve().parent / "config" / "foxglove_layout.json"
#: topics forwarded (relative to the run's namespace) and their decimation
FORWARDED = {"displacement": 10, "speed": 50, "valve_command": 10, "valve_state": 10,
             "controller_status": 1, "plant_status": 1}

ENVELOPE_SCHEMA = {
    "type": "object", "title": "agb live envelope",
    "properties": {"step": {"type": "integer"}, "t": {"type": "number", "description": "simulated time [s]"},
                   "rpm": {"type": "number"}, "peak_radial_um": {"type": "number"},
                   "peak_ux_v": {"type": "number"}, "peak_uy_v": {"type": "number"}}}


@dataclass
class EnvelopeWindow:
    """Peak radial displacement and peak |command| per ``window`` steps (pure)."""
    window: int = 100
    dt: float = 2e-4
    _n: int = 0
    _peak: float = 0.0
    _ux: float = 0.0
    _uy: float = 0.0
    _rpm: float = 0.0
    out: list = field(default_factory=list)

    def speed(self, omega: float) -> None:
        self._rpm = omega * 30.0 / math.pi

    def command(self, ux: float, uy: float) -> None:
        self._ux, self._uy = max(self._ux, abs(ux)), max(self._uy, abs(uy))

    def displacement(self, step: int, x: float, y: float) -> dict | None:
        """Add a sample; returns the window's summary when it is full."""
        self._peak = max(self._peak, math.hypot(x, y))
        self._n += 1
        if self._n < self.window:
            return None
        row = {"step": int(step), "t": step * self.dt, "rpm": self._rpm, "peak_radial_um": self._peak * 1e6,
               "peak_ux_v": self._ux, "peak_uy_v": self._uy}
        self._n, self._peak, self._ux, self._uy = 0, 0.0, 0.0, 0.0
        return row


class LiveServer:
    """The Foxglove WebSocket server (``foxglove.start_server``), with an event
    set when a client subscribes to a channel."""

    def __init__(self, port: int = 8765, host: str = "127.0.0.1", name: str = "agb run-up"):
        try:
            import foxglove
        except ImportError:
            raise RuntimeError("--live needs the foxglove-sdk package: pip install foxglove-sdk "
                               "(or agb[live])") from None
        self.foxglove = foxglove
        self.subscribed = threading.Event()
        srv = self

        class _Listener:
            def on_subscribe(self, client, channel):
                srv.subscribed.set()

            def on_unsubscribe(self, client, channel):
                pass

        self.context = foxglove.Context()
        self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context,
                                            server_listener=_Listener())  # type: ignore[arg-type]
        self.port = self.server.port
        self.url = f"ws://{host}:{self.port}"

    def channel(self, topic: str, msgtype: str | None = None, msgdef: str | None = None, json_schema=None):
        fg = self.foxglove
        if msgtype is not None and msgdef is not None:
            return fg.Channel(topic, message_encoding="cdr", context=self.context,
                              schema=fg.Schema(name=msgtype, encoding="ros2msg", data=msgdef.encode()))
        return fg.Channel(topic, message_encoding="json", context=self.context,
                          schema=fg.Schema(name=topic.strip("/").replace("/", "."), encoding="jsonschema",
                                           data=json.dumps(json_schema).encode()))

    def stop(self) -> None:
        self.server.stop()


class LiveView:
    """Forwarding of the run's topics to a :class:`LiveServer` (module doc).

    Not a node of its own: it adds raw subscriptions to ``node`` (the run's
    recorder, so nothing is added to the loop's handshake)."""

    def __init__(self, node, server: LiveServer, namespace: str, types: dict[str, str],
                 stamp_fn, dt: float = 2e-4, window: int = 100):
        from agb_common.qos import STREAM_SUB
        from agb_common.ros_common import message_type
        from agb_tools.bag import typestore
        ts = typestore()
        self.server, self.stamp_fn = server, stamp_fn
        self.sent: dict[str, int] = {}
        self.env = EnvelopeWindow(window=window, dt=dt)
        self.env_channel = server.channel(f"{namespace}/live/envelope", json_schema=ENVELOPE_SCHEMA)
        self._subs = []
        for rel, every in FORWARDED.items():
            if rel not in types:
                continue
            topic = f"{namespace}/{rel}"
            msgtype = types[rel]
            msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
            ch = server.channel(topic, msgtype, msgdef)
            self.sent[topic] = 0
            self._subs.append(node.create_subscription(
                message_type(msgtype), topic, self._forward(topic, ch, every, rel, msgtype), STREAM_SUB, raw=True))

    def _forward(self, topic, ch, every, rel, msgtype):
        from rclpy.serialization import deserialize_message

        from agb_common.ros_common import message_type
        count = [0]
        cls = message_type(msgtype) if rel in ("displacement", "speed", "valve_command") else None
        env = self.env

        def cb(raw: bytes):
            if cls is not None:
                m = deserialize_message(raw, cls)
                if rel == "displacement":
                    row = env.displacement(m.step, m.x, m.y)
                    if row is not None:
                        self.env_channel.log(row, log_time=self.stamp_fn())
                        self.sent["envelope"] = self.sent.get("envelope", 0) + 1
                elif rel == "speed":
                    env.speed(m.omega)
                else:
                    env.command(m.ux, m.uy)
            count[0] += 1
            if count[0] % every == 0 or every == 1:
                ch.log(raw, log_time=self.stamp_fn())
                self.sent[topic] += 1
        return cb

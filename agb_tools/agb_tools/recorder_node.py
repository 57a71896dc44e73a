"""``recorder_node``: record topics into a rosbag2 bag (MCAP), like ``ros2 bag record``.

ROS parameters: ``bag`` (output folder), ``topics`` (names to record; the
types are taken from the ROS graph once a publisher appears), ``overwrite``.
Set ``use_sim_time`` to stamp the records with the plant's ``/clock``.
Messages are stored as the received CDR bytes.

Durability of the bag: a chunk reaches the disk when it holds 256 KiB or is
0.25 s old (:mod:`agb_tools.mcap_file`; a 0.1 s timer also flushes a quiet
recording), so SIGKILL loses at most that, and ``agb bag recover`` makes the
rest a complete bag. Ctrl-C, SIGTERM and node destruction close the bag.

Loss detection: every agb message with a ``step`` field is checked against
the previous step of its topic (:class:`agb_tools.bag.StepTrack`). A gap is
logged (throttled), counted, published on ``/diagnostics``
(``diagnostic_msgs/DiagnosticArray``, status ``recorder``: received and lost
per topic; WARN while samples are being lost, agb_common/diagnostics.py) and written into the bag's ``metadata.yaml`` (``custom_data``
``agb.loop_checks``), where ``agb bag info`` shows it.

Authentication (loop_link.py, loop_auth.py): with a loop key (ROS parameter
``loop_key_file`` or ``$AGB_LOOP_KEY_FILE``) an agb message (one with a
``tag``) is recorded only if its MAC is valid for its topic and it is newer
than its sender's last one there; forged, unsigned and replayed messages are
dropped and counted (``rejected`` per topic, ``foreign`` in total, in
``/diagnostics``). The hot loop types are checked on the bytes (CDR tail),
the rest decoded first. Without a key everything received is recorded.
"""
from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from agb_common.diagnostics import WARN, Check, Diagnostics
from agb_common.params import ParamError
from agb_common.qos import STREAM_SUB
from agb_common.ros_common import Spec, declare_params, message_type, run_node
from agb_tools.bag import BagError, BagWriter

#: Subscriptions of the recorder: the project's stream profile (ros_common.py):
#: reliable, KEEP_ALL readers, so a sample the middleware has delivered is never
#: pushed out of the queue while the recorder's executor is busy (a chunk write
#: takes well under 10 ms; a loaded machine may stall a process for a few
#: hundred ms). The loop's writers keep the last 10,000 samples (2 s at 5 kHz)
#: for a lagging reader; anything lost beyond that is counted from the step
#: sequence, never hidden.
RECORD_QOS = STREAM_SUB
#: how often the pending chunk is checked for age [s]
FLUSH_CHECK = 0.1
#: topics published once per loop step (by the plant and as the answers to it)
LOOP_TOPICS = ("displacement", "speed", "valve_command", "valve_state")
PLANT_TOPICS = ("displacement", "speed")
#: with stop_after_plant_done: the longest wait for the loop's last samples after the plant's end [s]
STOP_LIMIT = 30.0


def qos_v9(q) -> dict:
    """An rclpy QoSProfile as rosbag2's metadata (version 9) writes offered QoS."""
    def dur(d):
        ns = d.nanoseconds
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
    return {"history": q.history.name.lower(), "depth": int(q.depth),
            "reliability": q.reliability.name.lower(), "durability": q.durability.name.lower(),
            "deadline": dur(q.deadline), "lifespan": dur(q.lifespan),
            "liveliness": q.liveliness.name.lower(),
            "liveliness_lease_duration": dur(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)}


class RecorderNode(Node):
    def __init__(self, bag: str | None = None, topics: list[str] | None = None,
                 types: dict[str, str] | None = None, stamp_fn=None, **kwargs):
        super().__init__("recorder", **kwargs)
        v = declare_params(self, [
            Spec("bag", bag or "bags/record", "output bag folder; must not exist unless overwrite is true"),
            Spec("topics", list(topics or ["displacement", "speed"]),
                 "topics to record (relative names resolve in the node's namespace)"),
            Spec("overwrite", False, "replace an existing bag folder"),
            Spec("stop_after_plant_done", False, "stop (close the bag, exit) once the paired plant is done "
                 "and every per-step loop topic recorded has its last step")])
        if not v["topics"]:
            raise ParamError(f"node {self.get_fully_qualified_name()}", "parameter topics",
                             "give at least one topic to record")
        bag = v["bag"]
        self.wanted = [self.resolve_topic_name(t) for t in v["topics"]]
        try:
            self.writer = BagWriter(bag, {}, overwrite=v["overwrite"])
        except (BagError, OSError) as exc:
            raise ParamError(f"node {self.get_fully_qualified_name()}", "parameter bag", str(exc)) from None
        # receive time in ns on the node's clock (simulated with use_sim_time);
        # an in-process owner may pass the simulation's own step time instead
        self.stamp_fn = stamp_fn or (lambda: self.get_clock().now().nanoseconds)
        self.lost_events = 0
        self.rejected: dict[str, int] = {}
        self._subs = {}
        # start-up handshake (agb_common/loop_link.py): ready once every wanted
        # topic is subscribed, so a plant that waits for the recorder loses no step
        from agb_common.loop_link import LoopLink
        self.link = LoopLink(self, "recorder", upstream_role="plant")
        for topic, msgtype in (types or {}).items():
            self._subscribe(self.resolve_topic_name(topic), msgtype)
        self._discover()
        # the recorder's housekeeping runs on wall time even with use_sim_time: the
        # simulated clock starts only once the plant steps, which waits for the recorder
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self._discover, clock=steady)
        self.create_timer(FLUSH_CHECK, self.writer.flush_if_due, clock=steady)
        self.diagnostics = Diagnostics(self, "recorder", self.health,
                                       [Check("lost", WARN, "samples lost in transit"),
                                        Check("rejected", WARN, "forged or replayed messages not recorded")],
                                       hardware_id=str(self.writer.path))
        self.done = False
        self.stop_after_plant_done = v["stop_after_plant_done"]
        self._final_step: int | None = None
        self._done_since: float | None = None
        self._final_holding = False
        if self.stop_after_plant_done:
            from agb_common.qos import STATE_SUB
            from agb_msgs.msg import PlantStatus
            self.create_subscription(PlantStatus, "plant_status", self._on_plant_status, STATE_SUB)
        self.create_timer(0.05, self._announce, clock=steady)
        self.get_logger().info(f"recording {self.wanted} into {bag}")

    def _on_plant_status(self, msg) -> None:
        if msg.state == "done" and self.link.session and msg.tag.session == self.link.session \
                and msg.tag.sender == self.link.upstream and self._final_step is None:
            self._final_step = int(msg.step)
            self._done_since = time.monotonic()
            # a plant that ended holding its input (the controller or the valve node gone)
            # will get no answers to its last steps: wait for its own topics only
            self._final_holding = bool(msg.holding)
            self.get_logger().info(f"plant done at step {msg.step}: recording the loop's last answers")

    def _check_done(self) -> None:
        """With ``stop_after_plant_done``: done once every per-step loop topic
        recorded has step ``final - 1`` (the plant's last measurement and the
        answers to it were published before the plant stopped; they travel on
        other writers, so each is waited for on its own), or, if one never
        comes (lost, counted in the bag), ``STOP_LIMIT`` s after the plant's end. A
        plant that ended holding its input (peer gone) is waited for on its own topics."""
        if self._final_step is None or self.done:
            return
        last = self._final_step - 1
        wait = PLANT_TOPICS if self._final_holding else LOOP_TOPICS
        behind = [t for t in self.wanted if t.rsplit("/", 1)[-1] in wait
                  and (t not in self.writer.tracks or self.writer.tracks[t].last is None
                       or self.writer.tracks[t].last < last)]
        if behind and time.monotonic() - self._done_since < STOP_LIMIT:
            return
        if behind:
            self.get_logger().warning(f"stopping {STOP_LIMIT:g} s after the plant's end without step {last} "
                                      f"of {', '.join(behind)}")
        self.done = True

    def _announce(self) -> None:
        self._check_done()
        missing = [t for t in self.wanted if t not in self._subs]
        if not self.link.session:
            self.link.announce("waiting", "a plant (session)")
        else:
            self.link.announce("waiting" if missing else "ready", ", ".join(missing))

    def _subscribe(self, topic: str, msgtype: str) -> None:
        if topic in self._subs:
            return
        pubs = self.get_publishers_info_by_topic(topic)
        self.writer.add_topic(topic, msgtype, qos=[qos_v9(pubs[0].qos_profile)] if pubs else None)
        writer, stamp, log = self.writer, self.stamp_fn, self.get_logger()
        cls = message_type(msgtype)
        check = self._checker(topic, msgtype, cls)

        write = writer.writer(topic)

        def cb(raw: bytes, topic=topic):
            if check is not None and not check(raw):
                return
            if write(stamp(), raw):
                self.lost_events += 1
                tr = writer.tracks[topic]
                log.warning(f"{topic}: step {tr.last} follows a gap; {tr.lost} samples lost so far",
                            throttle_duration_sec=1.0)
                self.diagnostics.update()
        self._subs[topic] = self.create_subscription(cls, topic, cb, RECORD_QOS, raw=True)

    def _checker(self, topic: str, msgtype: str, cls):
        """With a loop key: a function raw -> bool for an agb message type (its
        last field a LoopTag) that counts and refuses forged or replayed
        messages; None without a key or for other types."""
        link = self.link
        fields = list(cls.get_fields_and_field_types())
        if link.auth is None or not fields or fields[-1] != "tag":
            return None
        from rclpy.serialization import deserialize_message

        from agb_common.loop_auth import order_of, tag_from_cdr
        auth, guard, typename = link.auth, link.guard, msgtype.split("/")[-1]
        self.rejected.setdefault(topic, 0)
        fast = auth.cdr_checker(topic, typename)     # hot types: MAC, tag and step from the bytes, one pass

        def check(raw: bytes) -> bool:
            ok = fast(raw) if fast is not None else None
            if ok is None:              # not a fixed-layout type (or encoding): check the decoded message
                msg = deserialize_message(raw, cls)
                ok = None
                if auth.verify(topic, msg):
                    sender, session, mac = tag_from_cdr(raw)
                    ok = (sender, session, order_of(msg), mac)
            if ok:
                if guard.fresh(topic, *ok):
                    return True
                why = "replay"
            else:
                why = "signature"
            self.rejected[topic] += 1
            link.reject(f"{topic}: {'unsigned or bad signature' if why == 'signature' else 'replayed'}, "
                        "not recorded", why)
            self.diagnostics.update()
            return False
        return check

    def _discover(self) -> None:
        for name, kinds in self.get_topic_names_and_types():
            if name in self.wanted and name not in self._subs and kinds:
                self._subscribe(name, kinds[0])

    def status(self) -> dict:
        """Per topic: received messages and samples lost (from the step sequence)."""
        out = {t: {"received": n, "lost": self.writer.tracks[t].lost if t in self.writer.tracks else 0}
               for t, n in self.writer.counts.items()}
        for t, n in self.rejected.items():
            out.setdefault(t, {"received": 0, "lost": 0})["rejected"] = n
        return out

    @property
    def foreign(self) -> int:
        return self.link.foreign

    def health(self) -> dict:
        """Counters reported on /diagnostics: received and lost per topic, lost in all."""
        st = self.status()
        out: dict = {"lost": sum(v["lost"] for v in st.values()), "rejected": sum(self.rejected.values())}
        out.update({f"{t} {k}": v for t, d in st.items() for k, v in d.items()})
        return out

    def close(self) -> None:
        if not self.writer.closed:
            self.writer.close()
            lost = sum(v["lost"] for v in self.status().values())
            if lost:
                self.get_logger().warning(f"bag {self.writer.path} closed; {lost} samples lost in "
                                          "transit (see `agb bag info`)")

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(RecorderNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

"""``PlayerNode``: publish a bag's messages on their topics (``agb bag play``).

The schedule is :func:`agb_tools.bag_player.schedule`; this node owns the
publishers and the timing. Messages are published as the recorded CDR bytes
(rclpy ``publish(bytes)``), with the recorded type, so any agb node -- the
identifier, the controller in open loop, a user's node -- receives what the
rig or the simulation sent.

QoS of the players' publishers: the project's stream profile for writers
(``ros_common.STREAM_PUB``: reliable, volatile, keep-last 10,000, 2 s at
5 kHz), which any reliable or best-effort subscriber matches; a subscriber
may fall 2 s behind a timed playback before the middleware drops.
``/clock``: reliable, keep-last 10 (as the plant publishes its clock); the
plants publish a namespaced ``clock`` now: ``--remap /clock:=/agb/clock``.

Timing: with ``rate`` R > 0 each message is published when its due time
``(t - t0) / R`` has come (the thread sleeps until then; a late message is
published at once and the lag is reported). With R = 0 the player
publishes as fast as the subscribers take the data: after every batch of
half the smallest queue depth on the way (the publishers' 10,000, each
keep-last subscriber's depth) it waits until every subscriber has
acknowledged (``wait_for_all_acked``), so no queue overflows while the
subscribers keep taking. An acknowledgement means the sample is in the
subscriber's queue, not that its callback ran: a subscriber that stops
taking samples for more than its depth can still lose them. (The wait is
the middleware's heartbeat round, up to about 3 s with Fast DDS defaults,
hence batches rather than a wait per message.)
"""
from __future__ import annotations

import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from agb_common.qos import STREAM_PUB
from agb_common.ros_common import message_type
from agb_tools.bag import BagReader
from agb_tools.bag_player import CLOCK_TOPIC, CLOCK_TYPE, remapped, schedule

__all__ = ["PlayerNode", "PLAY_QOS"]

PLAY_QOS = STREAM_PUB
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


class PlayerNode(Node):
    """Plays ``bag``; see the module doc. ``stop`` (a callable) ends a loop early."""

    def __init__(self, bag, topics=None, rate: float = 1.0, loop: bool = False, remap=None,
                 clock_period: float = 1e-3, clock: bool = True, start_offset: float = 0.0, **kwargs):
        super().__init__("bag_player", **kwargs)
        self.reader = BagReader(bag)
        self.rate, self.loop = float(rate), bool(loop)
        self.events = schedule(self.reader, topics=topics, rate=self.rate, loop=self.loop,
                               clock_period=clock_period, remap=remap, clock=clock, start_offset=start_offset)
        self._first = next(self.events)            # validates the arguments before any publisher
        self.pubs: dict[str, object] = {}
        self.published: dict[str, int] = {}
        self.max_lag = 0.0
        # every played topic gets its publisher now, so subscribers can match before playback
        for t in (topics or list(self.reader.topics)):
            self._publisher(remapped(t, remap), self.reader.topics[t])
        if clock and CLOCK_TOPIC not in (topics or self.reader.topics):
            self._publisher(remapped(CLOCK_TOPIC, remap), CLOCK_TYPE)

    def _publisher(self, topic: str, msgtype: str):
        pub = self.pubs.get(topic)
        if pub is None:
            qos = CLOCK_QOS if msgtype == CLOCK_TYPE else PLAY_QOS
            pub = self.pubs[topic] = self.create_publisher(message_type(msgtype), topic, qos)
            self.published[topic] = 0
        return pub

    def wait_for_subscribers(self, timeout: float) -> list[str]:
        """Wait up to ``timeout`` s until every played topic, ``/clock`` included,
        has a subscriber (a late subscriber misses the first messages: volatile
        QoS); returns the topics still without one."""
        deadline = time.monotonic() + timeout
        while True:
            missing = [t for t, p in self.pubs.items() if p.get_subscription_count() == 0]
            if not missing or time.monotonic() >= deadline:
                return missing
            time.sleep(0.02)

    def _batch(self) -> int:
        """Messages between two acknowledgement waits: half the smallest queue on
        the way (the publishers' depth, every keep-last subscriber's depth)."""
        depths = [PLAY_QOS.depth]
        for t in self.pubs:
            for info in self.get_subscriptions_info_by_topic(t):
                q = info.qos_profile
                if q.history == HistoryPolicy.KEEP_LAST and q.depth > 0:
                    depths.append(q.depth)
        return max(1, min(depths) // 2)

    def _acked(self, timeout: float = 30.0) -> bool:
        return all(p.wait_for_all_acked(Duration(seconds=timeout)) for p in self.pubs.values())

    def play(self, stop=lambda: False, progress=None) -> dict:
        """Publish until the bag (or ``stop()``) ends; returns counts and timing."""
        ev = self._first
        start = time.monotonic()
        since_ack, batch, n, unacked = 0, self._batch(), 0, False
        events = self.events
        while ev is not None and not stop():
            pub = self._publisher(ev.topic, ev.msgtype)
            if ev.due is not None:
                lag = time.monotonic() - start - ev.due
                if lag < 0:
                    time.sleep(-lag)
                else:
                    self.max_lag = max(self.max_lag, lag)
            if ev.raw is None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(ev.t_ns, 1_000_000_000)
                pub.publish(c)
            else:
                pub.publish(ev.raw)
            self.published[ev.topic] += 1
            n += 1
            if self.rate == 0:
                since_ack += 1
                if since_ack >= batch:
                    unacked = not self._acked() or unacked
                    since_ack = 0
            if progress is not None and n % 5000 == 0:
                progress(n)
            ev = next(events, None)
        complete = self._acked()
        return {"published": dict(self.published), "messages": n, "wall_time_s": time.monotonic() - start,
                "max_lag_s": self.max_lag, "rate": self.rate, "acknowledged": complete and not unacked,
                "stopped": ev is not None}

    def destroy_node(self):
        self.reader.close()
        return super().destroy_node()

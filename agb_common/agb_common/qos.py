"""QoS profiles of every agb topic, chosen per kind of data (needs rclpy).

QoS, per kind of data
---------------------
``STREAM_PUB`` / ``STREAM_SUB`` — per-step data (displacement, valve_command,
valve_state, speed, bearing_state, impact_force). RELIABLE. Readers KEEP_ALL:
a reader never drops a sample it has been sent, so a burst from anyone (even
10,000 messages from a foreign publisher) cannot push a loop sample out of
its queue; every message reaches the callback and is used or counted. (Fast
DDS caps every reader at 5,000 samples unless told otherwise, which lost half
of a 10,000 burst for good within a process: config/fastdds_profiles.xml
raises the cap to STREAM_DEPTH, dds_profile.py.)
Writers KEEP_LAST with ``STREAM_DEPTH`` = 10,000 samples (2 s of 5 kHz
steps): a subscriber that lags (a recorder in another process, a busy
identifier) gets every sample as long as it is less than 2 s behind, while a
stalled or killed subscriber never blocks the loop (a KEEP_ALL writer blocks
``publish`` for up to 100 ms and then fails when a reader stops acknowledging:
measured here). In the lock-stepped loop at most one sample per topic is in
flight, so the depth only matters for observers.

``COMMAND_PUB`` / ``COMMAND_SUB`` — set-points that stay valid until replaced
(speed_command): RELIABLE, TRANSIENT_LOCAL, the writer keeps the latest one,
so a plant that starts (or restarts) after the run-up node still receives
the current set-point; readers KEEP_ALL (no set-point lost to a burst).

``STATE_PUB`` / ``STATE_SUB`` — one-shot state announced once and kept
(plant_status with the run's session id, loop_peers handshake,
controller_status): RELIABLE, TRANSIENT_LOCAL, the writer keeps its latest
sample; readers KEEP_ALL, so a reader gets the latest sample of every writer
whenever it starts.

``EVENT_PUB`` / ``EVENT_SUB`` — sporadic events (impact): RELIABLE,
VOLATILE (an old hammer blow must not hit a plant that starts later),
writer depth 1,000, readers KEEP_ALL.
"""
from __future__ import annotations

from agb_common import dds_profile

dds_profile.ensure()       # before rclpy creates a participant: 10,000-sample resource limits

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

__all__ = ["STREAM_DEPTH", "STREAM_PUB", "STREAM_SUB", "COMMAND_PUB", "COMMAND_SUB",
           "STATE_PUB", "STATE_SUB", "EVENT_PUB", "EVENT_SUB"]

_REL = ReliabilityPolicy.RELIABLE
STREAM_DEPTH = 10_000
STREAM_PUB = QoSProfile(depth=STREAM_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=_REL)
STREAM_SUB = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=_REL)
COMMAND_PUB = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=_REL,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_SUB = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=_REL,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_PUB = COMMAND_PUB
STATE_SUB = COMMAND_SUB
EVENT_PUB = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=_REL)
EVENT_SUB = STREAM_SUB

"""Playback schedule of a bag (core, no ROS): what to publish, on which topic, when.

:func:`schedule` walks a bag in time order (:class:`agb_tools.bag.BagReader`)
and yields :class:`Event`s: a recorded message (raw CDR, published as it is)
or a ``/clock`` tick. Timing: message ``i`` of a pass is due ``(t_i -
t_0) / rate`` seconds of wall time after the pass started, ``t`` being the
bag's log time; ``rate = 0`` means "no timing": the node then publishes as
fast as the subscribers acknowledge (:mod:`agb_tools.player_node`).

``/clock``: if the bag recorded ``/clock`` it is played like any topic;
otherwise a ``rosgraph_msgs/Clock`` with the log time is emitted before the
first message and then whenever the log time has advanced by
``clock_period`` [s] (1 ms: the plant's ``clock_every`` of 5 steps), always
before the messages it stamps, so ``use_sim_time`` nodes see the bag's time.
With ``loop`` the bag is replayed from its start; the clock then jumps back,
as with ``ros2 bag play --loop``.

Remapping: ``remap`` maps a recorded topic, or a namespace prefix such as
``/agb``, to a new name (exact topic names win over prefixes).
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from agb_tools.bag import BagError, BagReader

__all__ = ["Event", "schedule", "remapped", "CLOCK_TOPIC", "CLOCK_TYPE"]

CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


@dataclass(frozen=True)
class Event:
    due: float | None        # [s] after the start of playback (None: no timing)
    topic: str               # topic to publish on (after remapping)
    msgtype: str
    raw: bytes | None        # recorded CDR bytes; None for a synthesised /clock tick
    t_ns: int                # bag log time
    loop: int                # pass number (0 for the first)


def remapped(topic: str, remap: dict[str, str] | None) -> str:
    """``topic`` after ``remap`` (exact names first, then the longest namespace prefix)."""
    if not remap:
        return topic
    if topic in remap:
        return remap[topic]
    best = None
    for old in remap:
        pre = old.rstrip("/")
        if topic.startswith(pre + "/") and (best is None or len(pre) > len(best.rstrip("/"))):
            best = old
    return topic if best is None else remap[best].rstrip("/") + topic[len(best.rstrip("/")):]


def _check(rate: float, clock_period: float) -> None:
    if not (rate >= 0 and rate < float("inf")):
        raise BagError(f"rate must be a finite number >= 0 (0 = as fast as acknowledged), got {rate}")
    if not (clock_period > 0 and clock_period < float("inf")):
        raise BagError(f"clock period must be a positive number of seconds, got {clock_period}")


def schedule(reader: BagReader, topics: list[str] | None = None, rate: float = 1.0, loop: bool = False,
             clock_period: float = 1e-3, remap: dict[str, str] | None = None,
             clock: bool = True, start_offset: float = 0.0) -> Iterator[Event]:
    """Events of one playback (endless with ``loop``); see the module doc.
    ``start_offset`` [s]: skip the messages logged earlier than that after the bag's start."""
    _check(rate, clock_period)
    if not (start_offset >= 0 and start_offset < float("inf")):
        raise BagError(f"start offset must be a finite number of seconds >= 0, got {start_offset}")
    if topics:
        missing = [t for t in topics if t not in reader.topics]
        if missing:
            raise BagError(f"{reader.path}: no topic(s) {missing} in the bag (it has {sorted(reader.topics)})")
        chosen = list(topics)
    else:
        chosen = list(reader.topics)
    if not any(reader.counts[t] for t in chosen):
        raise BagError(f"{reader.path}: no messages on {chosen}")
    synth = clock and CLOCK_TOPIC not in chosen
    period = int(round(clock_period * 1e9))
    out = {t: remapped(t, remap) for t in chosen}
    clock_out = remapped(CLOCK_TOPIC, remap)
    t0 = None
    offset = 0.0                                   # wall seconds of the passes before
    n_pass = 0
    skip_ns = int(round(start_offset * 1e9))
    t_bag = reader.start_ns
    while True:
        last_clock, t_prev = None, None
        for topic, t, raw in reader.messages(chosen):
            if t - t_bag < skip_ns:
                continue
            if t0 is None:
                t0 = t
            due = None if rate == 0 else offset + (t - t0) * 1e-9 / rate
            if synth and (last_clock is None or t - last_clock >= period):
                last_clock = t
                yield Event(due, clock_out, CLOCK_TYPE, None, t, n_pass)
            yield Event(due, out[topic], reader.topics[topic], raw, t, n_pass)
            t_prev = t
        if t_prev is None or t0 is None:       # t0 is set with the first t_prev
            raise BagError(f"{reader.path}: no message after the start offset of {start_offset} s")
        if not loop:
            return
        offset += (t_prev - t0) * 1e-9 / rate + 1e-3 if rate else 0.0
        n_pass += 1

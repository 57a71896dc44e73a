"""Node health as ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``.

One mapping for every agb node, from the counters and states it keeps to a
diagnostic level, so the same fault reads the same way in every node:

* a **count** check (rejected inputs, foreign messages, refused calls, lost
  samples, ...) raises its level while the counter has grown since the
  previous report: a fault that happened in the last period is shown, one
  that is over is not (the cumulative counter stays in ``values``);
* a **state** check (watchdog tripped, actuator lost, valves at the bias,
  degraded, touchdown, ...) holds its level while the state is true.

The report's level is the highest of its checks (OK when none fires); its
message names the checks that fire, e.g. ``"ERROR: watchdog tripped; 3 new
rejected inputs"``. :func:`assess` is the pure mapping (no rclpy, tested
alone); :class:`Diagnostics` is the thin ROS side: a ``/diagnostics``
publisher (absolute topic, as ROS tools and the diagnostic aggregator
expect; the status name is the node's fully qualified name, so rigs in
different namespaces stay apart) that reports once a period and at once
when a node calls :meth:`Diagnostics.update` after a fault (only if the
level changed, so a burst of faults is not a burst of reports).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

__all__ = ["OK", "WARN", "ERROR", "STALE", "LEVEL_NAMES", "Check", "assess", "Diagnostics"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3          # diagnostic_msgs/DiagnosticStatus levels
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


@dataclass(frozen=True)
class Check:
    """``key`` of the node's counters; ``level`` when it fires; ``kind``
    ``"count"`` (fires when the counter grew since the last report) or
    ``"state"`` (fires while the value is true); ``text`` for the message."""
    key: str
    level: int
    text: str
    kind: str = "count"

    def __post_init__(self) -> None:
        if self.kind not in ("count", "state"):
            raise ValueError(f"check {self.key}: kind must be count or state, got {self.kind!r}")
        if self.level not in (OK, WARN, ERROR):
            raise ValueError(f"check {self.key}: level must be OK, WARN or ERROR, got {self.level!r}")


def assess(values: Mapping[str, object], checks: Iterable[Check],
           previous: Mapping[str, object] | None = None) -> tuple[int, str]:
    """(level, message) of a node whose counters/states are ``values``, given
    the ``values`` of its previous report (``None``: the first report, every
    non-zero counter counts as new)."""
    level, parts = OK, []
    for c in checks:
        v = values.get(c.key, 0)
        if c.kind == "state":
            fired = bool(v)
            text = c.text
        else:
            new = v - (previous.get(c.key, 0) if previous else 0)   # type: ignore[operator]
            fired = new > 0
            text = f"{new:g} new {c.text}"
        if fired and c.level > OK:
            level = max(level, c.level)
            parts.append(text)
    return level, f"{LEVEL_NAMES[level]}: " + "; ".join(parts) if parts else "OK"


class Diagnostics:
    """``/diagnostics`` of one node: ``collect()`` returns its counters and
    states (numbers or booleans; every one goes into ``values``), ``checks``
    map them to levels (:func:`assess`). Reports every ``period`` seconds of
    the node's clock (wall time unless ``use_sim_time``) and on
    :meth:`update` when the level changed."""

    def __init__(self, node: Any, label: str, collect: Callable[[], Mapping[str, object]],
                 checks: Iterable[Check], period: float = 1.0, hardware_id: str = "agb"):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.collect, self.checks = node, collect, tuple(checks)
        self.name = f"{node.get_fully_qualified_name()}: {label}"
        self.hardware_id = hardware_id
        self.level = OK
        self.message = "OK"
        self.reports = 0
        self._previous: Mapping[str, object] | None = None
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._timer = node.create_timer(period, self.publish)

    def update(self) -> None:
        """Report now if the level changed (call after a fault)."""
        level, _ = assess(self.collect(), self.checks, self._previous)
        if level != self.level:
            self.publish()

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        values = dict(self.collect())
        self.level, self.message = assess(values, self.checks, self._previous)
        self._previous = values
        st = DiagnosticStatus(level=bytes([self.level]), name=self.name, message=self.message,
                              hardware_id=self.hardware_id,
                              values=[KeyValue(key=k, value=_text(v)) for k, v in values.items()])
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        try:
            self._pub.publish(msg)
        except Exception:                  # context shut down while stopping: nothing to report to
            return
        self.reports += 1


def _text(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)

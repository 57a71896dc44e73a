"""``agb bag info|play|recover``: look at, replay and mend rosbag2 bags (no ``ros2 bag`` here).

* ``info PATH``: topics, types, counts, rates, duration, time range, the loop
  checks (gaps and repeats in each topic's ``step`` sequence) and whether the
  bag is complete; an interrupted bag is described from its MCAP file.
* ``play PATH``: publish the messages on their topics with their recorded
  timing scaled by ``--rate`` (0: as fast as the subscribers acknowledge), with
  ``/clock`` from the bag (``agb_tools.bag_player``).
* ``recover PATH``: rebuild the MCAP summary/indexes and ``metadata.yaml`` of a
  bag whose recorder was killed (``agb_tools.bag.recover``).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from agb_tools.cli import Result, UserError


def register(sub, common):
    p = sub.add_parser("bag", help="rosbag2 bags: info, play, recover")
    ss = p.add_subparsers(dest="action", required=True)
    i = ss.add_parser("info", parents=[common], help="topics, counts, time range, step gaps, completeness")
    i.add_argument("path", type=Path, help="bag folder")
    i.add_argument("--no-checks", action="store_true", help="skip the step-sequence checks (faster)")
    i.set_defaults(func=cmd_info)
    pl = ss.add_parser("play", parents=[common], help="publish a bag's messages on their topics")
    pl.add_argument("path", type=Path, help="bag folder")
    pl.add_argument("--rate", type=float, default=1.0,
                    help="playback speed factor (1 = recorded timing; 0 = as fast as subscribers "
                         "acknowledge); default 1")
    pl.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics")
    pl.add_argument("--loop", action="store_true", help="replay from the start until interrupted")
    pl.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW",
                    help="publish a topic (or a namespace, e.g. /agb:=/rig) under another name (repeatable)")
    pl.add_argument("--clock-period", type=float, default=1e-3,
                    help="[s] of bag time between /clock messages when the bag has no /clock (default 1e-3)")
    pl.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    pl.add_argument("--start-offset", type=float, default=0.0,
                    help="[s] start this far into the bag (default 0)")
    pl.add_argument("--wait", type=float, default=2.0,
                    help="[s] to wait for a subscriber on every played topic and /clock before starting "
                         "(default 2; starts at once when all are matched)")
    pl.set_defaults(func=cmd_play)
    r = ss.add_parser("recover", parents=[common],
                      help="rebuild metadata.yaml and the MCAP summary of an interrupted bag")
    r.add_argument("path", type=Path, help="bag folder")
    r.set_defaults(func=cmd_recover)


def _bag_error(exc) -> UserError:
    return UserError(str(exc))


def cmd_info(args) -> Result:
    from agb_tools.bag import BagError, bag_info
    try:
        info = bag_info(args.path, checks=not args.no_checks)
    except BagError as exc:
        raise _bag_error(exc) from None
    lines = [f"bag:       {info['bag']} ({info['file']}, {info['bytes'] / 1e6:.2f} MB)",
             f"status:    {info['status']}"]
    if info.get("start_ns") is not None:
        t0, t1 = info["start_ns"] * 1e-9, info["end_ns"] * 1e-9
        lines.append(f"time:      {t0:.6f} .. {t1:.6f} s (duration {t1 - t0:.6f} s)")
    lines.append(f"messages:  {info.get('messages', 0)}")
    lc = info.get("loop_checks") or {}
    w = max([len(t["topic"]) for t in info["topics"]] + [5])
    wt = max([len(t["type"]) for t in info["topics"]] + [34])
    lines.append(f"{'topic':{w}}  {'type':{wt}} {'count':>8} {'rate Hz':>9}  steps")
    for t in info["topics"]:
        c = lc.get(t["topic"])
        rate = t.get("rate_hz")
        steps = ""
        if c:
            steps = (f"{c['first_step']}..{c['last_step']} stride {c['stride']}" if c["received"] else "none")
            if c["event_topic"]:
                steps += " (events)"
            elif c["lost"] or c["repeats"]:
                steps += f", {c['lost']} lost in {c['gaps']} gaps, {c['repeats']} repeated"
                if c["gap_intervals"]:
                    steps += " first gaps: " + ", ".join(f"{a}->{b}" for a, b in c["gap_intervals"][:5])
        lines.append(f"{t['topic']:{w}}  {t['type']:{wt}} {t['count']:8d} "
                     f"{'' if rate is None else f'{rate:9.1f}':>9}  {steps}")
    health = info.get("health") or {}
    for name, d in (health.get("diagnostics") or {}).items():
        lines.append(f"health:    {name}: {d['reports']} reports, worst {d['worst']}"
                     + (f" ({d['worst_message']})" if d["worst"] != "OK" else "")
                     + f", last {d['last']}" + (f" ({d['last_message']})" if d["last"] != "OK" else ""))
    for node, p in (health.get("parameters") or {}).items():
        ch = p["changed"]
        lines.append(f"params:    {node}: {p['declared']} declared, {len(ch)} changed"
                     + (": " + ", ".join(f"{c['name']} = {c['value']} at {c['t']:.3f} s" for c in ch[:5])
                        + (f" (+{len(ch) - 5} more)" if len(ch) > 5 else "") if ch else ""))
    rec = info.get("recorder_loop_checks")
    if rec:
        lost = sum(c.get("lost", 0) for c in rec.values())
        lines.append(f"recorder:  counted {lost} samples lost while recording")
    if info.get("recovered"):
        r = info["recovered"]
        lines.append(f"recovered: {r.get('bytes_cut', 0)} bytes cut, {r.get('chunks_kept')} chunks kept"
                     + (f" ({r['problem']})" if r.get("problem") else ""))
    return Result(info, "\n".join(lines))


def _remaps(items: list[str]) -> dict[str, str]:
    out = {}
    for it in items:
        old, sep, new = it.partition(":=")
        if not sep or not old.startswith("/") or not new.startswith("/"):
            raise UserError(f"--remap {it!r}: expected /OLD:=/NEW (absolute names)")
        out[old] = new
    return out


def cmd_play(args) -> Result:
    import rclpy

    from agb_tools.bag import BagError
    from agb_tools.player_node import PlayerNode
    from agb_tools.runup import _StopOnSignal

    if not (math.isfinite(args.rate) and args.rate >= 0):
        raise UserError(f"--rate must be a finite number >= 0 (0 = as fast as acknowledged), got {args.rate}")
    if not (math.isfinite(args.wait) and args.wait >= 0):
        raise UserError(f"--wait must be a finite number of seconds >= 0, got {args.wait}")
    if not (math.isfinite(args.start_offset) and args.start_offset >= 0):
        raise UserError(f"--start-offset must be a finite number of seconds >= 0, got {args.start_offset}")
    if not (math.isfinite(args.clock_period) and args.clock_period > 0):
        raise UserError(f"--clock-period must be a positive number of seconds, got {args.clock_period}")
    remap = _remaps(args.remap)
    os.environ.setdefault("ROS_LOG_DIR", str(args.out / "ros_logs"))
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    node = None
    try:
        try:
            node = PlayerNode(args.path, topics=args.topics, rate=args.rate, loop=args.loop, remap=remap,
                              clock_period=args.clock_period, clock=not args.no_clock,
                              start_offset=args.start_offset, context=ctx)
        except BagError as exc:
            raise _bag_error(exc) from None
        unmatched = node.wait_for_subscribers(args.wait)
        with _StopOnSignal() as sig:
            res = node.play(stop=lambda: sig.signum is not None)
        if sig.signum is not None:
            raise KeyboardInterrupt
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    res["unmatched_topics"] = unmatched
    lines = [f"played {res['messages']} messages from {args.path} in {res['wall_time_s']:.2f} s "
             f"(rate {'as fast as acknowledged' if args.rate == 0 else args.rate}, "
             f"max lag {res['max_lag_s'] * 1e3:.1f} ms)"]
    lines += [f"  {t}: {n}" for t, n in sorted(res["published"].items())]
    if unmatched:
        lines.append(f"  no subscriber within {args.wait:g} s on: {', '.join(unmatched)}")
    if not res["acknowledged"]:
        lines.append("  warning: not every subscriber acknowledged every message")
    return Result(res, "\n".join(lines))


def cmd_recover(args) -> Result:
    from agb_tools.bag import BagError, recover
    try:
        res = recover(args.path)
    except BagError as exc:
        raise _bag_error(exc) from None
    lines = [f"{args.path}: {res['message']}"]
    for t, c in (res.get("loop_checks") or {}).items():
        if not c["event_topic"]:
            lines.append(f"  {t}: steps {c['first_step']}..{c['last_step']}, {c['received']} kept, "
                         f"{c['lost']} missing inside")
    return Result(res, "\n".join(lines))

"""Closed-loop (or open-loop) run-up over ROS 2, recorded as a rosbag2 bag.

:func:`run_runup` starts, in one process and on one executor, the plant
(lock-stepped), the valve node (``loop.valves: node`` of plant.yaml, the
default; with ``internal`` the plant steps the same valve model itself), the
controller in the requested mode, the run-up speed profile and a recorder,
each a node of its own; spins them until the plant has run the profile's
simulated duration (or a stop condition), and closes the bag. The nodes
meet through the start-up handshake (loop_link.py): the plant steps only
when the valve node, the controller, the run-up node and the recorder are
all ready, so the bag holds every step from 0. The bag holds the topics of
``RECORDED`` stamped with simulated time, with ROS's ``/parameter_events``
and ``/diagnostics`` (``HEALTH``; ``record_health``, default on): the
recorder is created first, so the bag has every node's declared parameters
(a ``new_parameters`` event per declaration) and any change at run time,
and each node's health report once a period, on a change of level and a
final one when the plant is done.

Delays of the loop, per sample Ts = 0.2 ms: the measurement of step k is
taken at the end of step k-1; the controller's command for it is applied
by the valves over step k (one sample of the stacks and their local PD,
the strain gauge of sample k read at k+1: piezo_valve.py), and the film
sees the resulting effective voltages over the same step k. That is the
rig's zero-order hold with one computation in between and no extra
transport delay: the DS1104 reads the probes and writes the DAC in the same
interrupt (thesis sec. 2.3). agb does not model the ADC/DAC conversion
times, the probes' and amplifiers' bandwidths or the stacks' 10 kHz
resonance (valve.yaml ``stack.dynamics: second_order`` adds it).

Security (README "Start-up, pairing and threat model"): each run draws a
secret loop key (``authenticate``, default on): written to a private
temporary file (mode 0600, in a 0700 folder), given to every node as the
ROS parameter ``loop_key_file``, and deleted as soon as the nodes have read
it; every loop message is then signed and checked (loop_auth.py). ROS
discovery is limited to this host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``)
unless ``network`` is set or the variable is already set.
"""
from __future__ import annotations

import gc
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["RunupConfig", "RunupResult", "run_runup", "print_progress"]

RECORDED = {
    "displacement": "agb_msgs/msg/DiscDisplacement",
    "speed": "agb_msgs/msg/RotorSpeed",
    "valve_command": "agb_msgs/msg/ValveCommand",
    "valve_state": "agb_msgs/msg/ValveState",
    "controller_status": "agb_msgs/msg/ControllerStatus",
    "plant_status": "agb_msgs/msg/PlantStatus",
    "bearing_state": "agb_msgs/msg/BearingState",
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
#: ROS's own topics in RECORDED (absolute: shared by every node of the domain; their
#: messages name the node, ParameterEvent.node and DiagnosticStatus.name)
HEALTH = ("/parameter_events", "/diagnostics")

#: wall time the nodes may take to find each other before the run is given up
START_TIMEOUT = 60.0
#: progress, start timeout and signals are looked at this often during a run [s of wall time]
PROGRESS_EVERY = 0.1


@dataclass
class RunupConfig:
    mode: str = "pid"                 # controller mode: off | p | pid | lqr
    start_rpm: float = 1000.0
    end_rpm: float = 11000.0
    rate_rpm_s: float = 4000.0        # ramp rate
    dwell: float = 0.1                # [s] at the start speed before the ramp
    hold: float = 0.05                # [s] at the end speed
    bag: Path = Path("out/bags/runup")
    plant_overrides: list[str] = field(default_factory=list)
    controller_overrides: list[str] = field(default_factory=list)
    namespace: str = "/agb"
    overwrite: bool = True
    network: bool = False             # False: ROS discovery limited to this host (README threat model)
    authenticate: bool = True         # a per-run secret key signs and checks every loop message
    command_timeout: float = 2.0      # [s] wall time the plant waits for a step's input before degrading
    live_port: int | None = None      # serve the run live to Foxglove on this port (live_view.py); 0: any free port
    live_wait: float = 0.0            # [s] with live_port: wait up to this long for a client to subscribe
    on_contact: str = "continue"      # sleeve contact (fe_nonlinear): continue | abort (run-up node: speed to 0)
    record_health: bool = True        # record /parameter_events and /diagnostics (HEALTH) too


@dataclass
class RunupResult:
    bag: Path
    mode: str
    steps: int
    sim_time: float
    wall_time: float
    touchdown_samples: int
    max_radius: float
    rejected_commands: int
    missed_commands: int
    valves: str = "node"              # where the valve model ran: node | internal
    foreign_messages: int = 0         # dropped by the loop's nodes as not from the run
    authenticated: bool = False       # the loop's messages were signed with a per-run key
    rejected_by: dict = field(default_factory=dict)   # foreign messages by cause (pairing/signature/replay)
    live: dict | None = None          # live view: url and messages sent per channel
    contact_events: int = 0           # sleeve contacts begun (fe_nonlinear's touchdown model; 0 for the others)
    contact_peak: float = 0.0         # [N] largest normal contact force
    aborted: tuple | None = None      # (t [s], rpm) where the run-up node aborted on contact
    step_wall_time: float = 0.0       # [s] wall time from the first step to the end (the handshake excluded)
    step_cpu_time: float = 0.0        # [s] CPU time of this process (all threads) over the same stretch


class _StopOnSignal:
    """SIGINT/SIGTERM set ``signum`` instead of interrupting a callback half-way
    (the events executor turns an exception raised inside its C++ loop into an
    opaque RuntimeError); the run loop then stops cleanly and the bag is closed."""

    def __enter__(self):
        import signal
        import threading
        self.signum = None
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.getsignal(sig)
                signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        self.signum = signum

    def __exit__(self, *exc):
        import signal
        for sig, old in self._old.items():
            if old is None:        # installed outside Python (rclpy): fall back to the default
                old = signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL
            signal.signal(sig, old)
        return False


def run_runup(cfg: RunupConfig, progress=None) -> RunupResult:
    """Run one run-up; ``progress(fraction, text)`` is called about every 5 %."""
    import rclpy
    from rclpy.clock import Clock as RosClock
    from rclpy.clock import ClockType
    from rclpy.task import Future

    from agb_common.params import load
    from agb_common.ros_common import make_executor
    from agb_controller.controller_node import ControllerNode
    from agb_plant_sim.plant import valve_overrides
    from agb_plant_sim.plant_node import PlantNode
    from agb_plant_sim.valve_node import ValveNode
    from agb_tools.recorder_node import RecorderNode
    from agb_tools.runup_node import RunupNode, profile_duration

    os.environ.setdefault("ROS_LOG_DIR", str(Path(cfg.bag).parent / "ros_logs"))
    if not cfg.network:
        # a simulated rig needs no network: only nodes on this host can reach it (README threat
        # model); an explicit ROS_AUTOMATIC_DISCOVERY_RANGE of the user's is kept
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    plant_params = load("agb_plant_sim:plant", cfg.plant_overrides)
    spinup = plant_params.float("speed.max_acceleration", positive=True)
    limit = plant_params.float("limits.displacement", positive=True)
    valves = plant_params.str("loop.valves", choices=("node", "internal"))
    duration = profile_duration(cfg.start_rpm, cfg.end_rpm, cfg.rate_rpm_s, cfg.dwell, cfg.hold, spinup)
    duration += 0.01  # margin: the plant stops at this simulated time, the same step in every run
    P = rclpy.parameter.Parameter

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    nodes = []
    keydir = None
    server = live = None
    try:
        ns = cfg.namespace
        auth = []
        if cfg.authenticate:
            import tempfile

            from agb_common.loop_auth import write_key
            keydir = tempfile.mkdtemp(prefix="agb-loop-key-")      # mode 0700
            write_key(Path(keydir) / "loop.key")
            auth = [P("loop_key_file", value=str(Path(keydir) / "loop.key"))]
        # the recorder first: its /parameter_events subscription then hears every other node
        # declare its parameters (one event each), so the bag holds the run's parameters
        topics = {t: ty for t, ty in RECORDED.items() if (valves == "node" or t != "valve_state")
                  and (cfg.record_health or t not in HEALTH)}
        plant = None
        recorder = RecorderNode(
            bag=str(cfg.bag), topics=list(topics), context=ctx, namespace=ns, types=topics,
            stamp_fn=lambda: int(round(plant.sim.k * plant.dt * 1e9)) if plant is not None else 0,
            parameter_overrides=auth + [P("overwrite", value=cfg.overwrite)])
        nodes.append(recorder)
        plant = PlantNode(context=ctx, namespace=ns, parameter_overrides=auth + [
            P("overrides", value=cfg.plant_overrides or [""]),
            P("duration", value=duration),
            P("command_timeout", value=float(cfg.command_timeout)),
            P("wait_for", value=["runup", "recorder"]),
            P("wait_for_speed", value=True)])
        nodes.append(plant)
        if valves == "node":
            nodes.append(ValveNode(context=ctx, namespace=ns, parameter_overrides=auth + [
                P("overrides", value=valve_overrides(plant_params) or [""])]))
        controller = ControllerNode(context=ctx, namespace=ns, parameter_overrides=auth + [
            P("overrides", value=cfg.controller_overrides or [""]),
            P("mode", value=cfg.mode)])
        nodes.append(controller)
        runup = RunupNode(context=ctx, namespace=ns, parameter_overrides=auth + [
            P("start_rpm", value=float(cfg.start_rpm)),
            P("end_rpm", value=float(cfg.end_rpm)),
            P("rate_rpm_s", value=float(cfg.rate_rpm_s)),
            P("dwell", value=float(cfg.dwell)),
            P("hold", value=float(cfg.hold)),
            P("limit", value=limit),
            P("on_contact", value=cfg.on_contact)])
        nodes.append(runup)
        keydir = _remove_key(keydir)        # every node holds the key: none left on disk
        if cfg.live_port is not None:
            from agb_tools.live_view import LAYOUT, LiveServer, LiveView
            server = LiveServer(port=cfg.live_port)
            live = LiveView(recorder, server, ns, topics, stamp_fn=recorder.stamp_fn, dt=plant.dt)
            print(f"live view: {server.url} (Foxglove: open connection -> Foxglove WebSocket; "
                  f"layout {LAYOUT})", file=sys.stderr, flush=True)
            if cfg.live_wait > 0 and not server.subscribed.wait(cfg.live_wait):
                print(f"live view: no client within {cfg.live_wait:g} s; running anyway", file=sys.stderr,
                      flush=True)

        ex = make_executor(ctx)
        for n in nodes:
            ex.add_node(n)
        # the executor runs the loop in C++ until the plant is done (issue 10: no Python spin
        # loop per message). This rclpy's EventsExecutor (7.1.6) does not come back from
        # spin_until_future_complete at its timeout while events keep coming, so a wall timer
        # of the plant node does the progress, the start timeout and a signal, and ends the
        # spin by completing the future
        finished = Future()
        plant.on_done = lambda: finished.done() or finished.set_result(True)
        t0 = time.monotonic()
        report = {"next": 0.0, "late": False}

        with _StopOnSignal() as stop:
            def tick() -> None:
                if stop.signum or not ctx.ok():
                    finished.done() or finished.set_result(False)
                    return
                if plant.state == "waiting" and time.monotonic() - t0 > START_TIMEOUT:
                    report["late"] = True
                    finished.done() or finished.set_result(False)
                    return
                frac = plant.sim.k * plant.dt / duration
                if progress is not None and frac >= report["next"]:
                    progress(min(frac, 1.0), f"{cfg.mode}: t = {plant.sim.k * plant.dt:6.3f} s, "
                             f"{plant.sim.omega * 60 / (2 * math.pi):7.0f} rpm, "
                             f"max |r| = {runup.max_radius * 1e6:6.1f} um")
                    report["next"] += 0.05
            timer = plant.create_timer(PROGRESS_EVERY, tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
            tick()
            # what the set-up built stays: the collector skips it during the run (gc.freeze)
            gc.freeze()
            while not finished.done():          # (without a timeout this rclpy's spin runs no timer)
                ex.spin_until_future_complete(finished, timeout_sec=3600.0)
            plant.destroy_timer(timer)
            gc.unfreeze()
            if report["late"]:
                raise RuntimeError(f"run-up did not start within {START_TIMEOUT:.0f} s: "
                                   f"the plant waits for {plant._gate_text}")
            if plant.done and progress is not None and report["next"] <= 1.0:
                progress(1.0, f"{cfg.mode}: t = {plant.sim.k * plant.dt:6.3f} s, "
                         f"{plant.sim.omega * 60 / (2 * math.pi):7.0f} rpm, "
                         f"max |r| = {runup.max_radius * 1e6:6.1f} um")
            wall = time.monotonic() - t0
            if "/diagnostics" in topics:
                _final_health(ex, nodes, recorder, stop)
            _drain(ex, recorder, stop)
        if stop.signum:
            raise KeyboardInterrupt     # after the finally below has closed the bag
        return RunupResult(bag=Path(cfg.bag), mode=cfg.mode, steps=plant.sim.k,
                           sim_time=plant.sim.k * plant.dt, wall_time=wall,
                           touchdown_samples=runup.touchdowns, max_radius=runup.max_radius,
                           rejected_commands=plant.rejected_commands,
                           missed_commands=plant.missed_commands, valves=valves,
                           foreign_messages=sum(getattr(n, "foreign", 0) for n in nodes),
                           authenticated=plant.link.authenticated,
                           rejected_by={k: sum(n.link.rejected_by.get(k, 0) for n in nodes if hasattr(n, "link"))
                                        for k in ("pairing", "signature", "replay")},
                           live=None if live is None else {"url": server.url, "sent": dict(live.sent)},
                           contact_events=runup.contact_events, contact_peak=runup.contact_peak,
                           aborted=runup.aborted, **_stepping_times(plant))
    finally:
        _remove_key(keydir)
        # recorder first (the bag is closed on every path), then the others, last made first
        for n in sorted(reversed(nodes), key=lambda n: not isinstance(n, RecorderNode)):
            n.destroy_node()
        if server is not None:
            server.stop()
        rclpy.try_shutdown(context=ctx)


def _stepping_times(plant) -> dict:
    st = plant.stepping
    if st is None or st[2] is None:
        return {}
    return {"step_wall_time": st[2] - st[0], "step_cpu_time": st[3] - st[1]}


def _remove_key(keydir):
    if keydir is not None:
        import shutil
        shutil.rmtree(keydir, ignore_errors=True)
    return None


def _final_health(ex, nodes, recorder, stop, limit: float = 10.0) -> None:
    """Each node publishes its health once more (the bag ends with every node's
    final counters); spin until the recorder has them all (or ``limit`` s)."""
    counts = recorder.writer.counts
    want = counts.get("/diagnostics", 0)
    for n in nodes:
        diag = getattr(n, "diagnostics", None)
        if diag is not None:
            diag.publish()
            want += 1
    t_end = time.monotonic() + limit
    while counts.get("/diagnostics", 0) < want and time.monotonic() < t_end and not stop.signum:
        ex.spin_once(timeout_sec=0.02)


def _drain(ex, recorder, stop, quiet: float = 0.2, limit: float = 10.0) -> None:
    """Spin until the recorder has written nothing for ``quiet`` seconds: the
    last answers and statuses of the run are in flight when the plant stops.
    ROS's HEALTH topics do not count (the nodes' 1 Hz reports never go quiet)."""
    counts = getattr(getattr(recorder, "writer", None), "counts", None)
    if counts is None:
        return

    def loop_count() -> int:
        return sum(v for k, v in counts.items() if k not in HEALTH)
    t_end = time.monotonic() + limit
    last, t_last = loop_count(), time.monotonic()
    while time.monotonic() < t_end and not stop.signum and time.monotonic() - t_last < quiet:
        ex.spin_once(timeout_sec=0.02)
        n = loop_count()
        if n != last:
            last, t_last = n, time.monotonic()


def print_progress(frac: float, text: str) -> None:
    print(f"[{frac * 100:5.1f} %] {text}", file=sys.stderr, flush=True)

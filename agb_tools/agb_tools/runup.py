"""Closed-loop (or open-loop) run-up over ROS 2, recorded as a rosbag2 bag.

:func:`run_runup` starts, in one process and on one executor, the plant
(lock-stepped), the controller in the requested mode, the run-up speed
profile and a recorder, spins them until the profile ends (or a stop
condition), and closes the bag. The bag holds ``displacement``, ``speed``,
``valve_command``, ``controller_status`` and ``bearing_state`` stamped with
simulated time.
"""
from __future__ import annotations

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
    "controller_status": "agb_msgs/msg/ControllerStatus",
    "bearing_state": "agb_msgs/msg/BearingState",
}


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


def _executor(ctx):
    """The events executor (about 10x faster round trips here, see
    ROS_ENV.md) unless AGB_EXECUTOR=single asks for the SingleThreadedExecutor."""
    from rclpy.executors import SingleThreadedExecutor
    if os.environ.get("AGB_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=ctx)
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor(context=ctx)


def run_runup(cfg: RunupConfig, progress=None) -> RunupResult:
    """Run one run-up; ``progress(fraction, text)`` is called about every 5 %."""
    import rclpy

    from agb_controller.controller_node import ControllerNode
    from agb_plant_sim.params import load
    from agb_plant_sim.plant_node import PlantNode
    from agb_tools.recorder_node import RecorderNode
    from agb_tools.runup_node import RunupNode, profile_duration

    os.environ.setdefault("ROS_LOG_DIR", str(Path(cfg.bag).parent / "ros_logs"))
    plant_params = load("plant", cfg.plant_overrides)
    spinup = plant_params.float("speed.max_acceleration", positive=True)
    limit = plant_params.float("limits.displacement", positive=True)
    duration = profile_duration(cfg.start_rpm, cfg.end_rpm, cfg.rate_rpm_s, cfg.dwell, cfg.hold, spinup)
    duration += 0.01  # margin: the run-up node ends the run, the plant's duration is a backstop

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    nodes = []
    try:
        ns = cfg.namespace
        plant = PlantNode(context=ctx, namespace=ns, parameter_overrides=[
            rclpy.parameter.Parameter("overrides", value=cfg.plant_overrides or [""]),
            rclpy.parameter.Parameter("duration", value=duration),
            rclpy.parameter.Parameter("command_timeout", value=2.0)])
        nodes.append(plant)
        controller = ControllerNode(context=ctx, namespace=ns, parameter_overrides=[
            rclpy.parameter.Parameter("overrides", value=cfg.controller_overrides or [""]),
            rclpy.parameter.Parameter("mode", value=cfg.mode)])
        nodes.append(controller)
        runup = RunupNode(context=ctx, namespace=ns, parameter_overrides=[
            rclpy.parameter.Parameter("start_rpm", value=float(cfg.start_rpm)),
            rclpy.parameter.Parameter("end_rpm", value=float(cfg.end_rpm)),
            rclpy.parameter.Parameter("rate_rpm_s", value=float(cfg.rate_rpm_s)),
            rclpy.parameter.Parameter("dwell", value=float(cfg.dwell)),
            rclpy.parameter.Parameter("hold", value=float(cfg.hold)),
            rclpy.parameter.Parameter("limit", value=limit)])
        nodes.append(runup)
        recorder = RecorderNode(
            bag=str(cfg.bag), topics=list(RECORDED), context=ctx, namespace=ns,
            types={t: ty for t, ty in RECORDED.items()},
            stamp_fn=lambda: int(round(plant.sim.k * plant.dt * 1e9)),
            parameter_overrides=[rclpy.parameter.Parameter("overwrite", value=cfg.overwrite)])
        nodes.append(recorder)

        ex = _executor(ctx)
        for n in nodes:
            ex.add_node(n)
        t0 = time.monotonic()
        next_report = 0.0
        # the plant publishes step 0 before the others subscribe: re-kick it
        plant._publish()
        with _StopOnSignal() as stop:
            while ctx.ok() and not runup.done and not plant.done and not stop.signum:
                ex.spin_once(timeout_sec=0.05)
                frac = plant.sim.k * plant.dt / duration
                if progress is not None and frac >= next_report:
                    progress(min(frac, 1.0), f"{cfg.mode}: t = {plant.sim.k * plant.dt:6.3f} s, "
                             f"{plant.sim.omega * 60 / (2 * math.pi):7.0f} rpm, "
                             f"max |r| = {runup.max_radius * 1e6:6.1f} um")
                    next_report += 0.05
        if stop.signum:
            raise KeyboardInterrupt     # after the finally below has closed the bag
        wall = time.monotonic() - t0
        return RunupResult(bag=Path(cfg.bag), mode=cfg.mode, steps=plant.sim.k,
                           sim_time=plant.sim.k * plant.dt, wall_time=wall,
                           touchdown_samples=runup.touchdowns, max_radius=runup.max_radius,
                           rejected_commands=plant.rejected_commands,
                           missed_commands=plant.missed_commands)
    finally:
        for n in reversed(nodes):       # recorder first: the bag is closed on every path
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def print_progress(frac: float, text: str) -> None:
    print(f"[{frac * 100:5.1f} %] {text}", file=sys.stderr, flush=True)

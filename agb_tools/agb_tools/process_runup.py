"""A run-up with every node in its own process, as a user starts them with
``ros2 run`` (issue 9: any order, separate processes; issue 15: the valve
node in the loop).

:func:`run_in_processes` starts the plant, the valve node (``loop.valves:
node``), the controller, the run-up profile and the recorder each as its own
OS process through the console scripts that the ``lib/<pkg>/<exe>`` wrappers
of ``ros2 run`` execute, with the same parameters :func:`agb_tools.runup.run_runup`
gives the nodes it spins in one process. The nodes meet through the start-up
handshake (loop_link.py); the plant exits when the profile's duration is
reached, the run-up node when its hold is over, the recorder once it has
recorded every loop sample up to the plant's last step
(``stop_after_plant_done``); the controller and the valve node, which run
until stopped, get SIGINT. With ``cfg.authenticate`` (the default) the nodes
share a per-run loop key in a private file (loop_auth.py), removed at the end. The recorder stamps the records with the plant's
simulated time (``use_sim_time``, its clock remapped to the plant's
namespaced ``clock``).

Nothing here waits on a fixed time: each process is waited for on its own
exit (with a generous wall-time limit for a hung run, reported as such).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from agb_tools.runup import RECORDED, RunupConfig

__all__ = ["ProcessRun", "Running", "run_in_processes", "node_commands", "expected_steps", "missing_steps"]

#: wall time after which a run that has not finished is reported as hung [s]
RUN_TIMEOUT = 900.0


@dataclass
class ProcessRun:
    bag: Path
    returncodes: dict[str, int | None]
    wall_time: float
    logs: dict[str, str] = field(default_factory=dict)
    hung: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.hung and all(rc == 0 for rc in self.returncodes.values())


def _exe(script: str) -> str:
    path = shutil.which(script, path=os.path.dirname(sys.executable)) or shutil.which(script)
    if not path:
        raise FileNotFoundError(f"console script {script} not found next to {sys.executable}")
    return path


def _list(values: list[str]) -> str:
    return "[" + ", ".join(repr(v) for v in (values or [""])) + "]"


def node_commands(cfg: RunupConfig, key_file: str | None = None) -> dict[str, list[str]]:
    """The command line of each node process (name -> argv); with ``key_file``
    every node signs and checks the loop's messages with that key (loop_auth.py)."""
    from agb_common.params import load
    from agb_plant_sim.plant import valve_overrides
    from agb_tools.runup_node import profile_duration

    plant_params = load("agb_plant_sim:plant", cfg.plant_overrides)
    valves = plant_params.str("loop.valves", choices=("node", "internal"))
    spinup = plant_params.float("speed.max_acceleration", positive=True)
    limit = plant_params.float("limits.displacement", positive=True)
    duration = profile_duration(cfg.start_rpm, cfg.end_rpm, cfg.rate_rpm_s, cfg.dwell, cfg.hold, spinup) + 0.01
    ns = cfg.namespace
    ros = ["--ros-args", "-r", f"__ns:={ns}"] + (["-p", f"loop_key_file:={key_file}"] if key_file else [])
    topics = [t for t in RECORDED if valves == "node" or t != "valve_state"]
    cmds = {
        "plant": [_exe("agb-plant-node"), *ros, "-p", f"overrides:={_list(cfg.plant_overrides)}",
                  "-p", f"duration:={duration!r}", "-p", "command_timeout:=2.0",
                  "-p", "wait_for:=['runup', 'recorder']", "-p", "wait_for_speed:=true"],
        "controller": [_exe("agb-controller-node"), *ros, "-p", f"mode:={cfg.mode}",
                       "-p", f"overrides:={_list(cfg.controller_overrides)}"],
        "runup": [_exe("agb-runup"), *ros, *(f for k in ("start_rpm", "end_rpm", "rate_rpm_s", "dwell", "hold")
                                             for f in ("-p", f"{k}:={float(getattr(cfg, k))!r}")),
                  "-p", f"limit:={limit!r}"],
        "recorder": [_exe("agb-recorder"), *ros, "-p", f"bag:={cfg.bag}", "-p", f"topics:={_list(topics)}",
                     "-p", f"overwrite:={'true' if cfg.overwrite else 'false'}",
                     "-p", "stop_after_plant_done:=true", "-p", "use_sim_time:=true",
                     "-r", f"/clock:={ns.rstrip('/')}/clock"],
    }
    if valves == "node":
        cmds["valve"] = [_exe("agb-valve-node"), *ros,
                         "-p", f"overrides:={_list(valve_overrides(plant_params))}"]
    return cmds


class Running:
    """What a ``during`` hook of :func:`run_in_processes` gets: the processes
    and their logs while the run goes on (for fault injection)."""

    def __init__(self, procs: dict, files: dict):
        self.procs, self._files = procs, files

    def log(self, name: str) -> str:
        f = self._files[name]
        f.flush()
        return Path(f.name).read_text(errors="replace")

    def wait_log(self, name: str, text: str, timeout: float = RUN_TIMEOUT) -> None:
        """Wait until ``text`` is in the log of ``name`` (a condition, not a time)."""
        deadline = time.monotonic() + timeout
        while text not in self.log(name):
            if self.procs[name].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{name} never logged {text!r}:\n{self.log(name)[-2000:]}")
            time.sleep(0.05)


def run_in_processes(cfg: RunupConfig, order: list[str] | None = None,
                     timeout: float = RUN_TIMEOUT, during=None,
                     stop_signal: int = signal.SIGINT) -> ProcessRun:
    """One run-up, each node in its own process, started in ``order``
    (default: recorder, run-up, controller, valve, plant; any order works).
    ``during(running)`` is called once every process is started (e.g. to kill
    one of them mid-run); the nodes that do not end on their own get
    ``stop_signal`` at the end."""
    keydir = None
    if getattr(cfg, "authenticate", False):
        import tempfile

        from agb_common.loop_auth import write_key
        keydir = tempfile.mkdtemp(prefix="agb-loop-key-")          # mode 0700
        write_key(Path(keydir) / "loop.key")
    cmds = node_commands(cfg, str(Path(keydir) / "loop.key") if keydir else None)
    order = [n for n in (order or ["recorder", "runup", "controller", "valve", "plant"]) if n in cmds]
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_LOG_DIR", str(Path(cfg.bag).parent / "ros_logs"))
    Path(cfg.bag).parent.mkdir(parents=True, exist_ok=True)
    logdir = Path(cfg.bag).parent
    procs: dict[str, subprocess.Popen] = {}
    files = {}
    t0 = time.monotonic()
    try:
        for name in order:
            files[name] = open(logdir / f"{Path(cfg.bag).name}.{name}.log", "w+")
            procs[name] = subprocess.Popen(cmds[name], stdout=files[name], stderr=subprocess.STDOUT, env=env)
        hung = []
        deadline = t0 + timeout
        if during is not None:
            during(Running(procs, files))
        for name in ("plant", "runup", "recorder"):      # these end on their own
            try:
                procs[name].wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                hung.append(name)
            if procs[name].returncode not in (None, 0):
                break                                     # a node failed: stop the others
        wall = time.monotonic() - t0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(stop_signal)
        for p in procs.values():
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    if keydir is not None:
        shutil.rmtree(keydir, ignore_errors=True)
    logs = {}
    for name, f in files.items():
        f.seek(0)
        logs[name] = f.read()
        f.close()
    return ProcessRun(bag=Path(cfg.bag), returncodes={n: p.returncode for n, p in procs.items()},
                      wall_time=wall, logs=logs, hung=hung)


def expected_steps(cfg: RunupConfig) -> int:
    """Steps the plant runs for ``cfg``'s profile (it stops at the first step
    whose simulated time reaches the duration): the last recorded measurement
    is step ``expected_steps - 1``."""
    import math

    from agb_common.params import load
    from agb_tools.runup_node import profile_duration
    p = load("agb_plant_sim:plant", cfg.plant_overrides)
    dt = p.float("step.dt", positive=True)
    spinup = p.float("speed.max_acceleration", positive=True)
    duration = profile_duration(cfg.start_rpm, cfg.end_rpm, cfg.rate_rpm_s, cfg.dwell, cfg.hold, spinup) + 0.01
    return math.ceil((duration - 1e-12) / dt)


def missing_steps(info: dict, namespace: str, steps: int,
                  topics: tuple[str, ...] = ("displacement", "speed", "valve_command", "valve_state")) -> list[str]:
    """What ``agb bag info --json`` (``info``) shows missing from a run of
    ``steps`` steps: each per-step loop topic must hold every step 0..steps-1
    exactly once, the bag must be complete and count no loss or repeat."""
    problems = []
    if not info.get("complete"):
        problems.append(f"bag not complete: {info.get('status')}")
    if info.get("lost_samples", 0) or info.get("repeated_samples", 0):
        problems.append(f"{info.get('lost_samples')} lost, {info.get('repeated_samples')} repeated samples")
    checks = info.get("loop_checks", {})
    for t in topics:
        topic = f"{namespace.rstrip('/')}/{t}"
        c = checks.get(topic)
        if c is None:
            problems.append(f"{topic} not in the bag")
            continue
        if (c["first_step"], c["last_step"], c["received"], c["lost"], c["repeats"]) != (0, steps - 1, steps, 0, 0):
            problems.append(f"{topic}: steps {c['first_step']}..{c['last_step']}, {c['received']} received, "
                            f"{c['lost']} lost, {c['repeats']} repeated (want 0..{steps - 1}, {steps})")
    return problems

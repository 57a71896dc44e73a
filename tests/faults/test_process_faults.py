"""Fault matrix, process rows (issue 9 / 15): a loop node killed mid run-up,
every node in its own process (agb_tools/process_runup.py).

| case | expected |
|---|---|
| controller SIGKILLed mid run-up | the plant goes degraded after command_timeout, holds the last effective voltages, puts the valves at the bias after input_hold (0.05 s simulated), counts every step without input; the run-up finishes; the bag has every displacement/speed step |
| valve node SIGKILLed mid run-up | the same on the plant's side; the controller trips actuator_lost (output held at the bias) |
| controller and valve node stopped with SIGTERM at the end | exit status 0, no traceback |

Kills happen on conditions (the plant logged that it steps and the bag has
data), never after a fixed time."""
from __future__ import annotations

import os
import signal
import time

import pytest

from agb_tools.bag import bag_info, read_bag
from agb_tools.process_runup import expected_steps, missing_steps, run_in_processes
from agb_tools.runup import RunupConfig

pytestmark = pytest.mark.ros


def _cfg(tmp_path, name):
    # 6,000 -> 9,000 rpm: ~4,700 steps, long enough that a kill after the first
    # chunk of the bag is mid-run
    return RunupConfig(mode="pid", start_rpm=6000, end_rpm=9000, rate_rpm_s=5000, dwell=0.02, hold=0.02,
                       bag=tmp_path / name, namespace=f"/pf{os.getpid()}_{name}")


def _kill_when_stepping(victim, bag):
    def during(run):
        run.wait_log("plant", "loop complete: stepping")
        # mid-run: the bag holds a few chunks (~300 kB, some hundred steps; the MCAP
        # header alone is there from the start)
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            mcaps = list(bag.glob("*.mcap")) if bag.exists() else []
            if mcaps and mcaps[0].stat().st_size > 300_000:
                break
            assert run.procs["plant"].poll() is None, run.log("plant")[-2000:]
            time.sleep(0.05)
        run.procs[victim].send_signal(signal.SIGKILL)
    return during


def _killed_run(tmp_path, victim):
    cfg = _cfg(tmp_path, f"kill_{victim}")
    run = run_in_processes(cfg, during=_kill_when_stepping(victim, cfg.bag))
    logs = {k: v[-3000:] for k, v in run.logs.items()}
    assert run.returncodes[victim] == -signal.SIGKILL, logs
    for n in ("plant", "runup", "recorder"):
        assert run.returncodes[n] == 0, (n, logs)
    steps = expected_steps(cfg)
    assert missing_steps(bag_info(cfg.bag), cfg.namespace, steps, topics=("displacement", "speed")) == []
    bag = read_bag(cfg.bag)
    status = [m for _, m in bag[f"{cfg.namespace}/plant_status"]]
    return cfg, run, bag, status, steps


def _plant_held_then_bias(status, steps):
    final = status[-1]
    assert final.state == "done" and final.step == steps
    # the plant's status goes 'degraded' at the step whose input never came: the last
    # such transition is the kill (on a heavily loaded machine a peer process starved for
    # command_timeout can trip it once earlier; that episode recovers and is counted too)
    i = max(j for j in range(1, len(status)) if status[j].state == "degraded"
            and status[j - 1].state != "degraded")
    lost_at = status[i].step
    assert lost_at < steps - 250                            # killed well before the end
    # every step from there ran without its input, and was counted
    assert final.missed_inputs - status[i].missed_inputs == steps - lost_at
    # the valves at the bias input_hold = 0.05 s (250 steps) of simulated time after the loss
    # (+1: 250 x 0.2 ms is not exactly 0.05 s in floating point)
    first_bias = min(m.step for m in status[i:] if m.at_bias)
    assert first_bias - lost_at in (250, 251)
    assert final.at_bias and final.holding


def test_controller_killed_mid_runup(tmp_path):
    cfg, run, bag, status, steps = _killed_run(tmp_path, "controller")
    _plant_held_then_bias(status, steps)
    assert run.returncodes["valve"] == 0


def test_valve_node_killed_mid_runup(tmp_path):
    cfg, run, bag, status, steps = _killed_run(tmp_path, "valve")
    _plant_held_then_bias(status, steps)
    ctrl = [m for _, m in bag[f"{cfg.namespace}/controller_status"]]
    assert any(m.actuator_lost for m in ctrl)              # the controller's watchdog acted
    assert run.returncodes["controller"] == 0


def test_sigterm_stops_the_loop_nodes_cleanly(tmp_path):
    cfg = RunupConfig(mode="pid", start_rpm=6000, end_rpm=6500, rate_rpm_s=5000, dwell=0.02, hold=0.02,
                      bag=tmp_path / "term", namespace=f"/pf{os.getpid()}_term")
    run = run_in_processes(cfg, stop_signal=signal.SIGTERM)
    assert run.ok, {k: v[-2000:] for k, v in run.logs.items()}
    assert not any("Traceback" in v for v in run.logs.values())
    assert missing_steps(bag_info(cfg.bag), cfg.namespace, expected_steps(cfg)) == []

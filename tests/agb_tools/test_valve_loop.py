"""The piezo valves as their own node in the lock-stepped loop (issue 15):
plant -> displacement -> controller -> valve_command -> valve node ->
valve_state -> plant, one sample of the valves per step. The same run-up with
the valve model inside the plant (``loop.valves: internal``) gives the same
trajectory: the same valve model steps on the same commands, only in another
node, so the decoded bags agree exactly and the summaries within 1e-9."""
from __future__ import annotations

import os

import numpy as np
import pytest

from agb_tools.analysis import envelope, runup_arrays, synchronous_amplitude
from agb_tools.bag import fields, read_bag
from agb_tools.runup import RunupConfig, run_runup

pytestmark = pytest.mark.ros

NS = "/vloop"


def summary(bag, ns=NS, limit=2e-5) -> dict:
    """The figures of merit `agb runup` reports, from a bag."""
    a = runup_arrays(bag, ns)
    env, sync = envelope(a), synchronous_amplitude(a)
    i = int(env["peak"].argmax())
    return {"steps": float(len(a["step"])), "peak": float(env["peak"][i]), "peak_rpm": float(env["rpm"][i]),
            "sync_x_max": float(sync["x_amp"].max()), "sync_y_max": float(sync["y_amp"].max()),
            "touchdowns": float(np.count_nonzero(np.hypot(a["x"], a["y"]) > limit))}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("vloop")
    res = {}
    for valves in ("node", "internal"):
        res[valves] = run_runup(RunupConfig(mode="pid", start_rpm=6000, end_rpm=7000, rate_rpm_s=5000,
                                            dwell=0.02, hold=0.02, bag=out / valves, namespace=NS,
                                            plant_overrides=[f"loop.valves={valves}"]))
    return res


@pytest.mark.slow
def test_valve_node_run_equals_in_process_valves(runs):
    a, b = read_bag(runs["node"].bag), read_bag(runs["internal"].bag)
    for topic, names in ((f"{NS}/displacement", ("step", "x", "y")), (f"{NS}/speed", ("step", "omega", "angle")),
                         (f"{NS}/valve_command", ("step", "ux", "uy"))):
        fa, fb = fields(a[topic], *names), fields(b[topic], *names)
        for n in names:
            assert np.array_equal(fa[n], fb[n]), (topic, n)
    sa, sb = summary(runs["node"].bag), summary(runs["internal"].bag)
    for k in sa:
        assert sa[k] == pytest.approx(sb[k], rel=1e-9, abs=0.0), k


def test_bag_records_every_step_and_the_valve_states(runs):
    r = runs["node"]
    bag = read_bag(r.bag)
    d = fields(bag[f"{NS}/displacement"], "step")["step"]
    assert d.tolist() == list(range(r.steps))              # every step from 0, once
    vs = bag[f"{NS}/valve_state"]
    assert [m.step for _, m in vs] == d.tolist()           # one valve state answers each step
    u = np.array([m.effective_voltage for _, m in vs])
    cmd = fields(bag[f"{NS}/valve_command"], "ux")["ux"]
    # the effective voltages follow the commands differentially about the 5 V bias
    # (PD loop on: within 0.05 V of the command once settled, test_piezo_valve)
    assert np.all((u >= 0) & (u <= 10))
    assert np.max(np.abs(0.5 * (u[:, 0] - u[:, 1]) - cmd)) < 0.05 + np.max(np.abs(np.diff(cmd)))
    assert r.missed_commands == 0 and r.rejected_commands == 0 and r.foreign_messages == 0
    st = bag[f"{NS}/plant_status"]
    assert st[-1][1].state == "done" and st[-1][1].valve_source == "node"


def test_separate_processes_equal_in_process_valves_and_miss_no_step(runs, tmp_path):
    """Plant, valve node, controller, run-up and recorder each in its own process
    (the console scripts `ros2 run` executes; the plant first, the run-up last,
    any order works), meeting through the handshake: the run finishes on its own, the bag holds
    every step of every per-step loop topic once (`agb bag info`), and the whole
    trajectory equals the in-process-valve run's exactly, the ramp included: the
    run-up node is not in the plant's lockstep, but it schedules its ramp when the
    dwell begins (SpeedCommand.start_time = the dwell's end), so the plant starts the
    ramp at the same step as in one process however late the command arrives within
    the dwell (before issue 10's scheduled commands it arrived a load-dependent number
    of steps late, and J4's statically unstable PID made that a different trajectory)."""
    from agb_tools.bag import bag_info
    from agb_tools.process_runup import expected_steps, missing_steps, run_in_processes
    ns = f"/vproc{os.getpid()}"
    cfg = RunupConfig(mode="pid", start_rpm=6000, end_rpm=7000, rate_rpm_s=5000, dwell=0.02, hold=0.02,
                      bag=tmp_path / "procs", namespace=ns)
    run = run_in_processes(cfg, order=["plant", "controller", "recorder", "valve", "runup"])
    assert run.ok, {k: v[-2000:] for k, v in run.logs.items()}
    assert "steps late" not in run.logs.get("plant", ""), run.logs.get("plant", "")[-2000:]
    steps = expected_steps(cfg)
    assert steps == runs["internal"].steps
    assert missing_steps(bag_info(cfg.bag), ns, steps) == []
    a, b = read_bag(cfg.bag), read_bag(runs["internal"].bag)
    wb = fields(b[f"{NS}/speed"], "omega")["omega"]
    w0 = cfg.start_rpm * np.pi / 30.0
    ramp = int(np.flatnonzero(wb > w0 * (1 + 1e-9))[0])    # first step of the ramp
    assert ramp > int(cfg.dwell / 2e-4)                    # after the spin-up and the dwell
    assert wb[-1] == pytest.approx(cfg.end_rpm * np.pi / 30.0)   # ... and the end speed is reached
    for t, names in (("displacement", ("step", "x", "y")), ("speed", ("step", "omega", "angle")),
                     ("valve_command", ("step", "ux", "uy"))):
        fa, fb = fields(a[f"{ns}/{t}"], *names), fields(b[f"{NS}/{t}"], *names)
        for n in names:
            assert np.array_equal(fa[n], fb[n]), (t, n)    # every step, the ramp and hold included

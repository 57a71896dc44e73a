"""Closed-loop run-up over ROS 2 (plant, controller, run-up profile and
recorder nodes on a real executor) recorded into a rosbag2 bag and read
back; the recorder leaves a complete bag when destroyed mid-run."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from agb_tools.analysis import runup_arrays, synchronous_amplitude
from agb_tools.bag import BagError, fields, read_bag
from agb_tools.runup import RunupConfig, run_runup

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def runups(tmp_path_factory):
    out = tmp_path_factory.mktemp("runup")
    res = {}
    for mode in ("off", "pid"):
        res[mode] = run_runup(RunupConfig(mode=mode, start_rpm=6000, end_rpm=11000, rate_rpm_s=5000,
                                          dwell=0.05, hold=0.02, bag=out / mode,
                                          namespace=f"/ru_{mode}"))
    return res


@pytest.mark.slow
def test_bag_is_complete_and_consistent(runups):
    r = runups["pid"]
    bag = read_bag(r.bag)
    disp = fields(bag["/ru_pid/displacement"], "step", "x", "y")
    cmd = fields(bag["/ru_pid/valve_command"], "step", "ux", "uy")
    # lock-step: every step recorded once, every measurement answered by a command
    assert np.array_equal(disp["step"], np.arange(disp["step"][0], disp["step"][-1] + 1))
    assert len(disp["step"]) >= r.steps - 2
    assert set(cmd["step"]) == set(disp["step"][:len(cmd["step"])])
    assert r.missed_commands == 0 and r.rejected_commands == 0
    assert np.all(np.isfinite(disp["x"])) and np.all(np.abs(cmd["ux"]) <= 5.0)
    t = np.array([t for t, _ in bag["/ru_pid/displacement"]])
    assert np.all(np.diff(t) >= 0)
    assert (t[-1] - t[0]) * 1e-9 == pytest.approx(r.sim_time, abs=1e-3)   # stamped with simulated time


def test_runup_bag_records_parameter_events_and_diagnostics(runups):
    """By default a run-up bag also holds ROS's /parameter_events (the recorder is made
    first, so every other node's declarations are in it, with the values in force) and
    /diagnostics (each node's reports; the plant's last one after it is done)."""
    from agb_common.params import load
    r, ns = runups["pid"], "/ru_pid"
    bag = read_bag(r.bag, ["/parameter_events", "/diagnostics"])
    declared: dict = {}
    for _, ev in bag["/parameter_events"]:
        for p in ev.new_parameters:
            declared.setdefault(ev.node, {})[p.name] = p.value
    assert {f"{ns}/{n}" for n in ("plant", "valve", "controller", "runup")} <= set(declared)
    ctrl = declared[f"{ns}/controller"]
    assert list(ctrl["pid.kp"].double_array_value) == load("agb_controller:controller").floats("pid.kp", 2)
    assert ctrl["mode"].string_value == "pid"
    assert declared[f"{ns}/runup"]["start_rpm"].double_value == 6000.0
    reports: dict = {}
    for _, m in bag["/diagnostics"]:
        for s in m.status:
            reports.setdefault(s.name.split(":")[0], []).append(s)
    assert {f"{ns}/{n}" for n in ("plant", "valve", "controller", "runup", "recorder")} <= set(reports)
    last = {kv.key: kv.value for kv in reports[f"{ns}/plant"][-1].values}
    assert last["state"] == "done" and int(last["step"]) == r.steps      # the final report
    assert int(last["rejected_inputs"]) == r.rejected_commands and int(last["missed_inputs"]) == r.missed_commands
    # the readers cope: bag info tracks steps of the loop topics only and sums up the health topics,
    # analyze finds the run's namespace beside ROS's root-level topics
    from agb_tools.analysis import analyze_runup
    from agb_tools.bag import bag_info
    info = bag_info(r.bag)
    assert info["status"] == "complete; no step gaps" and "/diagnostics" not in info["loop_checks"]
    h = info["health"]
    assert h["parameters"][f"{ns}/controller"]["declared"] == len(ctrl) and not h["parameters"][f"{ns}/controller"]["changed"]
    assert h["diagnostics"][f"{ns}/plant: plant"]["reports"] == len(reports[f"{ns}/plant"])
    assert analyze_runup(r.bag).namespace == ns


def test_pid_reduces_the_synchronous_response_at_the_critical_speed(runups):
    """Crossing the first critical speeds of the FE rotor on the MRE bearing
    (6,000-11,000 rpm): the PID lowers the 1X peak at the disc (a physical
    consequence of the damping it adds). J4's quantitative claim, 1X at
    7,000 rpm falling by more than 50 %, is the next test."""
    peaks = {}
    for mode, r in runups.items():
        s = synchronous_amplitude(runup_arrays(r.bag, f"/ru_{mode}"))
        peaks[mode] = s["x_amp"].max()
    assert peaks["pid"] < peaks["off"]


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="J4's PID diverges statically in Y on the calibrated rig (KpY B*yy = 2.86 "
                   "MN/m = the horizontal stiffness of film + housing at 4 bar; real pole +183 1/s at 7,000 rpm): "
                   "uy sits on the +5 V rail around 7,000 rpm, so the 1X ratio (below 0.5 on the ramp) is not "
                   "J4's linear effect (scoreboard rows J4-PID-stable, J4-1X-PID)")
def test_pid_halves_the_1x_amplitude_at_7000_rpm(runups):
    """J4 Fig. 7 / sec. 4: at 7,000 rpm "a similar and significant reduction (more
    than 50 %) in the vibration amplitude"; 50 % exactly, 1X of X and of Y, with
    the controller in its linear range (no command on the +-5 V rail within
    +-250 rpm of 7,000 rpm)."""
    from agb_tools.analysis import amplitude_at
    amp = {}
    for mode, r in runups.items():
        s = synchronous_amplitude(runup_arrays(r.bag, f"/ru_{mode}"))
        amp[mode] = [amplitude_at(s["rpm"], s[k], 7000.0) for k in ("x_amp", "y_amp")]
    a = runup_arrays(runups["pid"].bag, "/ru_pid")
    cmd = fields(read_bag(runups["pid"].bag)["/ru_pid/valve_command"], "step", "ux", "uy")
    rpm = np.interp(cmd["step"], a["step"], a["omega"]) * 30 / np.pi
    near = np.abs(rpm - 7000.0) < 250.0
    assert np.abs(np.concatenate([cmd["ux"][near], cmd["uy"][near]])).max() < 5.0
    assert max(p / o for p, o in zip(amp["pid"], amp["off"])) < 0.5


def test_recorder_destroyed_mid_run_leaves_a_readable_bag(tmp_path, executor, ros_context):
    from rclpy.node import Node

    from agb_msgs.msg import DiscDisplacement
    from agb_tools.recorder_node import RecorderNode

    rec = RecorderNode(bag=str(tmp_path / "b"), topics=["d"], context=ros_context,
                       types={"d": "agb_msgs/msg/DiscDisplacement"})
    src = Node("src", context=ros_context)
    pub = src.create_publisher(DiscDisplacement, "d", 100)
    executor.add_node(rec)
    executor.add_node(src)
    assert executor.spin_until(lambda: pub.get_subscription_count() > 0)
    for k in range(50):
        pub.publish(DiscDisplacement(step=k, x=1e-6 * k))
    assert executor.spin_until(lambda: rec.writer.counts["/d"] == 50)
    executor.remove_node(rec)
    rec.destroy_node()                       # e.g. SIGTERM -> run_node -> destroy
    msgs = read_bag(tmp_path / "b")["/d"]
    assert [m.step for _, m in msgs] == list(range(50))


def test_incomplete_bag_is_refused_clearly(tmp_path):
    (tmp_path / "x").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml"):
        read_bag(tmp_path / "x")


@pytest.mark.slow
def test_agb_runup_cli_json(tmp_path):
    # lqr: a loop that stays linear on the calibrated rig (J4's PID saturates there, see above)
    r = subprocess.run([sys.executable, "-m", "agb_tools.cli", "runup", "--modes", "lqr", "--from", "6000",
                        "--to", "7000", "--rate", "5000", "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["modes"]["lqr"]["steps"] > 1000
    assert (tmp_path / "runup_envelope.png").stat().st_size > 10_000
    assert (tmp_path / "waterfall_lqr.png").stat().st_size > 10_000
    # a linear rotor excited by unbalance only: the waterfall is 1X (thesis Figs. 4.7-4.8)
    assert doc["modes"]["lqr"]["waterfall_1x_energy_share"] > 0.9
    assert (tmp_path / "bags" / "runup_lqr" / "metadata.yaml").exists()


def test_agb_runup_cli_rejects_bad_speeds(tmp_path):
    r = subprocess.run([sys.executable, "-m", "agb_tools.cli", "runup", "--to", "nan", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--to" in r.stderr and "Traceback" not in r.stderr


def test_waterfall_finds_a_tone_at_its_frequency():
    """The waterfall's spectrum of a 1X tone peaks at the running frequency
    with the tone's amplitude (Hann window, amplitude-corrected)."""
    import numpy as np

    from agb_tools.analysis import waterfall
    dt, f = 2e-4, 125.0
    t = np.arange(0, 1.0, dt)
    a = {"x": 3e-6 * np.sin(2 * np.pi * f * t), "omega": np.full(t.size, 2 * np.pi * f)}
    wf = waterfall(a, dt, window=0.1)
    i = wf["amp"].argmax(axis=1)
    assert np.allclose(wf["freq_hz"][i], f, atol=2.5)          # zero-padded bin spacing 2.5 Hz
    assert np.allclose(wf["amp"].max(axis=1), 3e-6, rtol=0.02)  # scalloping < 2 % at 4x padding


def test_interrupted_runup_leaves_a_complete_bag(tmp_path):
    """Ctrl-C in the middle of a run-up: `agb` stops with status 130 and a
    one-line message, and the bag written so far is closed and readable."""
    import os
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "agb_tools", "runup", "--modes", "off", "--quiet",
                             "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ))
    mcap = tmp_path / "bags" / "runup_off" / "runup_off.mcap"
    deadline = time.monotonic() + 120
    while not mcap.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    # let it record a few thousand steps: wait on the bag's size, not on the clock (a loaded
    # machine may take seconds to start stepping)
    while (not mcap.exists() or mcap.stat().st_size < 300_000) and time.monotonic() < deadline \
            and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    msgs = read_bag(tmp_path / "bags" / "runup_off")["/agb/displacement"]
    steps = [m.step for _, m in msgs]
    assert len(steps) > 100 and steps == list(range(steps[0], steps[0] + len(steps)))
    # and it stopped when asked, not at the end of the profile (13,562 steps; the run loop
    # notices a signal within its 0.1 s progress tick)
    assert steps[-1] < 13_561, f"the run-up went on to its end after Ctrl-C ({steps[-1]} steps)"

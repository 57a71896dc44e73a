"""Fault matrix, bag rows (issue 9): real processes killed mid-run.

| case | expected |
|---|---|
| standalone recorder SIGKILLed after 6 s | MCAP not empty; `agb bag recover` makes a complete bag both readers open |
| `agb runup` SIGKILLed mid-run | `agb bag recover` gives a complete bag: every step from 0, no gap |
| recorder misses samples | counted from the step sequence: log, /diagnostics, metadata.yaml, `agb bag info` agree |
| recorder on an existing bag | one-line error, exit status 2 |

Processes are started with the node modules' ``main`` (what ``ros2 run``
executes) and killed on teardown; no assertion depends on timing (a kill
after a wait only has to find *something* written, which the 0.25 s flush
interval guarantees long before)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agb_tools.bag import bag_info, read_bag

pytestmark = pytest.mark.ros


@pytest.fixture
def procs():
    started = []

    def start(*argv, **kw):
        p = subprocess.Popen([sys.executable, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=dict(os.environ), **kw)
        started.append(p)
        return p
    yield start
    for p in started:
        if p.poll() is None:
            p.kill()
        try:
            p.communicate(timeout=30)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass


def _wait_for_bytes(path: Path, n: int, proc, timeout=900.0) -> None:
    # a condition; the limit only bounds a broken run (a process start-up plus the plant's
    # model build under heavy load must not count as a failure)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size >= n:
            return
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.05)
    raise AssertionError(f"{path} did not reach {n} bytes within {timeout} s")


def _mcap_steps(bag: Path, topic: str) -> list[int]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    (f,) = bag.glob("*.mcap")
    with open(f, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [int(m.step) for _, ch, _, m in r.iter_decoded_messages(topics=[topic])]


def _agb(*argv, timeout=300):
    r = subprocess.run([sys.executable, "-m", "agb_tools", *argv], capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stdout, r.stderr


def test_recorder_killed_after_6_s_leaves_a_recoverable_bag(tmp_path, procs):
    ns = f"/rk{os.getpid()}"
    bag = tmp_path / "rec"
    plant = procs("-m", "agb_plant_sim.plant_node", "--ros-args", "-r", f"__ns:={ns}",
                  "-p", "overrides:=['model=equivalent_2dof']", "-p", "lockstep:=false")
    rec = procs("-m", "agb_tools.recorder_node", "--ros-args", "-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                "-p", "topics:=['displacement', 'speed']")
    mcap = bag / "rec.mcap"
    _wait_for_bytes(mcap, 50_000, rec)                  # recording (chunks on disk)
    time.sleep(6.0)
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=30)
    plant.send_signal(signal.SIGINT)
    size = mcap.stat().st_size
    assert size > 50_000 and not (bag / "metadata.yaml").exists()
    code, out, err = _agb("bag", "recover", str(bag), "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["changed"] and res["messages"] > 1000
    info = bag_info(bag)
    assert info["complete"] and info["recovered"]
    steps = [m.step for _, m in read_bag(bag, [f"{ns}/displacement"])[f"{ns}/displacement"]]
    assert _mcap_steps(bag, f"{ns}/displacement") == steps          # the second reader agrees
    lc = info["loop_checks"][f"{ns}/displacement"]
    # whatever the free-running plant's publisher dropped is counted, never hidden
    assert lc["received"] == len(steps) and lc["last_step"] - lc["first_step"] + 1 == len(steps) + lc["lost"]


def test_runup_killed_mid_run_is_recovered_whole(tmp_path, procs):
    out = tmp_path / "out"
    run = procs("-m", "agb_tools", "runup", "--modes", "off", "--quiet", "--out", str(out))
    bag = out / "bags" / "runup_off"
    _wait_for_bytes(bag / "runup_off.mcap", 600_000, run)          # a few chunks in
    run.send_signal(signal.SIGKILL)
    run.wait(timeout=30)
    assert not (bag / "metadata.yaml").exists()
    code, text, err = _agb("bag", "info", str(bag))
    assert code == 0 and "incomplete" in text and "agb bag recover" in text
    code, text, err = _agb("bag", "recover", str(bag), "--json")
    assert code == 0, err
    info = bag_info(bag)
    assert info["complete"] and info["lost_samples"] == 0 and info["repeated_samples"] == 0
    steps = [m.step for _, m in read_bag(bag, ["/agb/displacement"])["/agb/displacement"]]
    assert len(steps) > 100 and steps == list(range(len(steps)))    # every step from 0, in order
    assert _mcap_steps(bag, "/agb/displacement") == steps
    # and the offline analysis runs on what was kept
    code, text, err = _agb("analyze", "--bag", str(bag), "--json", "--no-plot", "--out", str(tmp_path))
    assert code == 0, err
    assert json.loads(text)["samples"] == len(steps)


def test_recorder_counts_and_reports_missed_samples(tmp_path, executor, ros_context):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node

    from agb_msgs.msg import DiscDisplacement
    from agb_tools.recorder_node import RecorderNode

    rec = RecorderNode(bag=str(tmp_path / "b"), topics=["d"], context=ros_context,
                       types={"d": "agb_msgs/msg/DiscDisplacement"})
    src = Node("src", context=ros_context)
    pub = src.create_publisher(DiscDisplacement, "d", 1000)
    diags = []
    src.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    executor.add_node(rec)
    executor.add_node(src)
    assert executor.spin_until(lambda: pub.get_subscription_count() > 0)
    sent = [k for k in range(300) if not 100 <= k < 133 and not 200 <= k < 242]   # 33 and 42 missing
    for k in sent:
        pub.publish(DiscDisplacement(step=k))
    assert executor.spin_until(lambda: rec.writer.counts["/d"] == len(sent))
    assert rec.status()["/d"] == {"received": len(sent), "lost": 75}
    def lost_reported():   # WARN with the count (agb_common/diagnostics.py)
        return any(s.level[0] == 1 and {kv.key: kv.value for kv in s.values}.get("lost") == "75"
                   for d in diags for s in d.status)
    assert executor.spin_until(lost_reported, 10)
    executor.remove_node(rec)
    rec.destroy_node()
    info = bag_info(tmp_path / "b")
    assert info["lost_samples"] == 75 and info["loop_checks"]["/d"]["gap_intervals"] == [[99, 133], [199, 242]]
    assert info["recorder_loop_checks"]["/d"]["lost"] == 75


def test_recorder_on_an_existing_bag_is_a_one_line_error(tmp_path):
    (tmp_path / "b").mkdir()
    r = subprocess.run([sys.executable, "-m", "agb_tools.recorder_node", "--ros-args", "-p", f"bag:={tmp_path / 'b'}"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "exists already" in r.stderr and r.stderr.strip().count("\n") == 0

"""`agb bag play` over ROS 2: a run-up bag played into a subscriber arrives
complete and in order with /clock from the bag; a hammer test recorded next
to the online identifier is identified offline (`agb identify --bag`) and,
played into a fresh identifier node, reproduces the online modal estimate.

The player runs as its own process (`python -m agb_tools bag play`), as a
user would start it; the receiving nodes are spun in the test process."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

pytestmark = pytest.mark.ros

ALL = QoSProfile(depth=50_000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def _play(bag, *args):
    return subprocess.Popen([sys.executable, "-m", "agb_tools", "bag", "play", str(bag), "--json", "--wait", "60",
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))


def _spin_while(ex, proc, done, timeout=180.0):
    """Spin until the player has exited and ``done()``; returns the player's JSON."""
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and not (proc.poll() is not None and done()):
            ex.spin_once(timeout_sec=0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def runup_bag(tmp_path_factory):
    from agb_tools.runup import RunupConfig, run_runup
    out = tmp_path_factory.mktemp("play")
    r = run_runup(RunupConfig(mode="pid", start_rpm=6000, end_rpm=6500, rate_rpm_s=5000, dwell=0.02, hold=0.02,
                              bag=out / "runup", namespace="/pl"))
    return r.bag


def test_runup_bag_played_arrives_complete_and_in_order(runup_bag, executor, ros_context):
    from rosgraph_msgs.msg import Clock

    from agb_msgs.msg import DiscDisplacement, RotorSpeed, ValveCommand
    from agb_tools.bag import read_bag
    rec = read_bag(runup_bag)
    want = {t: [m.step for _, m in rec[t]] for t in ("/pl/displacement", "/pl/speed", "/pl/valve_command")}
    got = {t: [] for t in want}
    clocks = []
    sub = Node("check", context=ros_context)
    for t, ty in (("/pl/displacement", DiscDisplacement), ("/pl/speed", RotorSpeed),
                  ("/pl/valve_command", ValveCommand)):
        sub.create_subscription(ty, t, lambda m, t=t: got[t].append(m.step), ALL)
    sub.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10 ** 9 + m.clock.nanosec), ALL)
    executor.add_node(sub)
    proc = _play(runup_bag, "--rate", "0", "--topics", *want)
    res = _spin_while(executor, proc, lambda: all(len(got[t]) == len(want[t]) for t in want))
    assert res["acknowledged"] and not res["unmatched_topics"]
    for t in want:
        assert got[t] == want[t], t                     # every message, in the recorded order
    assert want["/pl/displacement"] == list(range(len(want["/pl/displacement"])))
    # /clock from the bag's (simulated) time: every 1 ms, never backwards
    assert clocks and clocks == sorted(clocks) and clocks[0] == 0
    assert np.all(np.diff(clocks) >= 1_000_000)


def test_timed_playback_keeps_the_recorded_spacing(runup_bag, executor, ros_context):
    """--rate 0.5: the bag's duration takes at least twice as long (the player
    waits for each message's time; a lower bound, not a timing assertion)."""
    from agb_msgs.msg import RotorSpeed
    from agb_tools.bag import bag_info
    info = bag_info(runup_bag, checks=False)
    got = []
    sub = Node("check2", context=ros_context)
    sub.create_subscription(RotorSpeed, "/x/speed", lambda m: got.append(m.step), ALL)
    executor.add_node(sub)
    proc = _play(runup_bag, "--rate", "0.5", "--topics", "/pl/speed", "--remap", "/pl:=/x", "--no-clock")
    n = next(t["count"] for t in info["topics"] if t["topic"] == "/pl/speed")
    res = _spin_while(executor, proc, lambda: len(got) == n)
    assert got == list(range(n))
    assert res["wall_time_s"] >= info["duration_s"] / 0.5


@pytest.mark.slow
@pytest.mark.slow
def test_hammer_test_identified_offline_and_replayed_equals_online(tmp_path, ros_context):
    """The original run: the FE plant (free-running, valves off for speed) at
    3,000 rpm, hit through trigger_impact, with identifier_node and the
    recorder listening (keep-all readers: every sample reaches both).
    Offline `agb identify --bag` and `agb bag play` into a fresh identifier
    must give the online estimate within 0.1 % in frequency and 1 % in
    damping (issue 17); the replayed identifier receives the same samples, so
    it is expected to match to rounding."""
    from rclpy.experimental import EventsExecutor

    from agb_identification.identifier_node import IdentifierNode
    from agb_msgs.srv import RunIdentification, TriggerImpact
    from agb_plant_sim.plant_node import PlantNode
    from agb_tools.recorder_node import RecorderNode

    ov = ["fe_linear.valves=false"]
    ns, w = "/idt", 3000 * math.pi / 30
    ex = EventsExecutor(context=ros_context)
    plant = PlantNode(context=ros_context, namespace=ns, parameter_overrides=[
        Parameter("overrides", value=ov), Parameter("lockstep", value=False),
        Parameter("steps_per_tick", value=10), Parameter("tick", value=0.002),
        Parameter("allowed_callers", value=["*"])])  # the probe calls trigger_impact (unauthenticated: anyone)
    dt = plant.dt
    rec = RecorderNode(bag=str(tmp_path / "hammer"), topics=["displacement", "speed", "impact_force"],
                       types={"displacement": "agb_msgs/msg/DiscDisplacement", "speed": "agb_msgs/msg/RotorSpeed",
                              "impact_force": "agb_msgs/msg/ImpactForce"},
                       stamp_fn=lambda: int(round(plant.sim.k * dt * 1e9)), context=ros_context, namespace=ns)
    probe = Node("probe", context=ros_context, namespace=ns)
    hit = probe.create_client(TriggerImpact, "trigger_impact")
    run = probe.create_client(RunIdentification, "run_identification")
    nodes = [plant, rec, probe]
    for n in nodes:
        ex.add_node(n)

    def spin_until(pred, timeout=120.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not pred():
            ex.spin_once(timeout_sec=0.01)
        assert pred()

    def steps(n):
        k = plant.sim.k + n
        spin_until(lambda: plant.sim.k >= k)

    def call(cli, req):
        fut = cli.call_async(req)
        spin_until(fut.done, 30.0)
        return fut.result()

    ident = None
    try:
        spin_until(lambda: hit.service_is_ready())
        plant.sim.set_speed(w, 0.0)                            # the drive (no run-up node in this test)
        spin_until(lambda: plant.sim.omega == w)
        steps(1500)                                            # settle the unbalance response (0.3 s)
        ident = IdentifierNode(context=ros_context, namespace=ns,
                               parameter_overrides=[Parameter("allowed_callers", value=["*"])])
        ex.add_node(ident)
        nodes.append(ident)
        spin_until(lambda: run.service_is_ready() and len(ident.disp) > 0)
        steps(1000)                                            # reference (0.2 s)
        assert call(hit, TriggerImpact.Request(fx=20.0, fy=0.0, duration=1e-3)).accepted
        steps(1250)
        assert call(hit, TriggerImpact.Request(fx=0.0, fy=20.0, duration=1e-3)).accepted
        steps(1250)
        k_end = plant.sim.k
        spin_until(lambda: max(ident.disp) >= k_end and max(ident.speed) >= k_end)
        online = call(run, RunIdentification.Request(window=0.0))
        assert online.success, online.message
        k_first = min(ident.disp)
        ex.remove_node(rec)
        rec.destroy_node()                                     # closes the bag
        nodes.remove(rec)
    finally:
        for n in nodes:
            ex.remove_node(n)
            n.destroy_node()
    on = online.estimate
    # offline, from the bag (its spin-up is dropped: the reference is longer than the node's)
    r = subprocess.run([sys.executable, "-m", "agb_tools", "identify", "--bag", str(tmp_path / "hammer"),
                        "--json", "--no-plot", "--set", ov[0], "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)["speeds"]
    off_f = [m["freq_hz"] for m in row["modes"]]
    off_z = [m["zeta"] for m in row["modes"]]
    np.testing.assert_allclose(off_f, on.natural_frequency, rtol=1e-3)
    np.testing.assert_allclose(off_z, on.damping_ratio, rtol=1e-2)
    # replayed from where the online identifier's buffer began, into a fresh identifier
    ex2 = EventsExecutor(context=ros_context)
    fresh = IdentifierNode(context=ros_context, namespace="/idp",
                           parameter_overrides=[Parameter("allowed_callers", value=["*"])])
    probe2 = Node("probe2", context=ros_context, namespace="/idp")
    run2 = probe2.create_client(RunIdentification, "run_identification")
    for n in (fresh, probe2):
        ex2.add_node(n)
    try:
        proc = _play(tmp_path / "hammer", "--rate", "0", "--remap", f"{ns}:=/idp", "--no-clock",
                     "--start-offset", repr((k_first - 0.5) * dt))
        _spin_while(ex2, proc, lambda: fresh.disp and max(fresh.disp) >= k_end and max(fresh.speed) >= k_end)
        assert min(fresh.disp) >= k_first - 2 and len(fresh.force) == len(ident.force)
        fut = run2.call_async(RunIdentification.Request(window=0.0))
        deadline = time.monotonic() + 60
        while not fut.done() and time.monotonic() < deadline:
            ex2.spin_once(timeout_sec=0.01)
        replay = fut.result()
    finally:
        for n in (fresh, probe2):
            ex2.remove_node(n)
            n.destroy_node()
    assert replay.success, replay.message
    np.testing.assert_allclose(replay.estimate.natural_frequency, on.natural_frequency, rtol=1e-3)
    np.testing.assert_allclose(replay.estimate.damping_ratio, on.damping_ratio, rtol=1e-2)
    assert list(replay.estimate.whirl) == list(on.whirl) == ["backward", "forward"]
    print(f"online {list(on.natural_frequency)} {list(on.damping_ratio)}; offline {off_f} {off_z}; "
          f"replay {list(replay.estimate.natural_frequency)} {list(replay.estimate.damping_ratio)}")

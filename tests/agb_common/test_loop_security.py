"""Issue 16 must-show: a second process forging loop messages during a run-up.

The intruder (tests/agb_common/intruder.py, its own process, no key) copies the genuine
tags (sender, session and MAC) off the run's topics and publishes forged and
replayed valve commands, speed commands, displacements, valve states and
loop_peers announcements while the plant steps. The run's bag must hold the
same loop data as a run without the intruder (the ids, MACs and session of
the tags differ per run by design: new random ids and a new key each run; the
status counters differ by exactly the rejected messages), and the nodes'
counters must show every forgery.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agb_tools.bag import BagReader

HERE = Path(__file__).resolve().parent
N = 20                     # forgeries of each kind

#: a PID run-up of about 11.1 s of simulated time (55,500 steps, ~10 s of wall time here): long
#: enough for the intruder process to forge, have every forgery acknowledged (its reliable writers
#: wait for the readers' acknowledgements, which follow Fast DDS's heartbeats), find the services and
#: call them while the plant steps. With dwell 0.2 s the run was over before the intruder found the
#: services (issue 10's raw-CDR loop); with 3.0 s (20,500 steps) it was too, once in a fresh clone
#: on 2026-12-24 ("services not found" after the run). The plant waits up to
#: 60 s of wall time for each step's input, so a machine stalled by other load cannot put it
#: into its degraded mode (which would change the trajectory) in one run and not the other.
PROFILE = dict(mode="pid", start_rpm=1000.0, end_rpm=3000.0, rate_rpm_s=4000.0, dwell=10.0, hold=0.05,
               command_timeout=60.0)
LOOP_TOPICS = ("displacement", "speed", "valve_command", "valve_state", "bearing_state")
#: fields that count the rejected messages (they must differ by exactly those)
COUNTERS = ("foreign_messages",)


def _loop_data(bag: Path, ns: str) -> dict:
    """Per loop topic: the decoded messages without their tag (ids and MAC differ
    per run) and without the counters of rejected messages."""
    out = {}
    with BagReader(bag) as r:
        for topic, t_ns, m in r.decoded([f"{ns}/{t}" for t in LOOP_TOPICS]):
            rel = topic[len(ns) + 1:]
            fields = {f: _plain(getattr(m, f)) for f in m.__dataclass_fields__
                      if f not in ("tag", "__msgtype__") + COUNTERS}
            if rel == "valve_state" and m.step == 0:
                # the command of step 0 has stamp 0 (simulated time), which valve_node replaces
                # by its wall clock: a per-run value by design
                del fields["header"]["stamp"]
            out.setdefault(rel, []).append((t_ns, fields))
    return out


def _plain(v):
    if hasattr(v, "__dataclass_fields__"):
        return {f: _plain(getattr(v, f)) for f in v.__dataclass_fields__ if f != "__msgtype__"}
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def _statuses(bag: Path, ns: str, topic: str) -> list:
    with BagReader(bag) as r:
        return [m for _, _, m in r.decoded([f"{ns}/{topic}"])]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    rclpy = pytest.importorskip("rclpy")  # noqa: F841
    from agb_tools.runup import RunupConfig, run_runup
    d = tmp_path_factory.mktemp("sec")
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", os.environ.get("ROS_DOMAIN_ID", "0"))
    # the run-up limits discovery to this host; the intruder is on this host too
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ns_a, ns_b = "/sec_intruded", "/sec_clean"
    proc = subprocess.Popen([sys.executable, str(HERE / "intruder.py"), ns_a, str(N)], env=env,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert json.loads(proc.stdout.readline()).get("ready"), "the intruder did not start"
        a = run_runup(RunupConfig(bag=d / "intruded", namespace=ns_a, **PROFILE))
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    report = [json.loads(line) for line in out.splitlines() if line.strip()]
    b = run_runup(RunupConfig(bag=d / "clean", namespace=ns_b, **PROFILE))
    return {"a": a, "b": b, "ns_a": ns_a, "ns_b": ns_b, "report": report}


def _report(runs, key):
    got = [r for r in runs["report"] if key in r]
    assert got, f"intruder report: {runs['report']}"
    return got[0]


def test_the_intruder_forged_every_kind_during_the_run(runs):
    rep = _report(runs, "sent")
    assert set(rep["sent"]) == {"cmd_stray", "cmd_copied", "cmd_replay", "speed_copied", "speed_replay",
                                "disp_copied", "state_copied", "peer_forged"}
    # all its forgeries were acknowledged by the readers, and its calls answered, while
    # the plant was still stepping
    calls = _report(runs, "calls")
    assert rep["step"] <= calls["step"] < runs["a"].steps, (rep, calls, runs["a"].steps)
    assert runs["a"].authenticated and runs["b"].authenticated


def test_the_intruders_service_calls_and_parameter_change_are_refused_with_a_reason(runs):
    calls = _report(runs, "calls")
    n = calls["n_calls"]
    names = [c[0] for c in calls["calls"]]
    assert names.count("set_mode") == names.count("trigger_impact") == n and "set_parameters" in names
    for name, ok, why in calls["calls"]:
        assert not ok, (name, why)
        if name == "set_parameters":
            assert "keyed" in why and "read-only" in why
        else:
            # the copied tag is the run-up node's, but its MAC is that of a speed command
            assert why.startswith("refused: bad signature"), why
    ns = runs["ns_a"]
    assert _statuses(runs["a"].bag, ns, "controller_status")[-1].refused_calls == n + 1
    assert _statuses(runs["a"].bag, ns, "plant_status")[-1].refused_calls == n
    assert _statuses(runs["a"].bag, ns, "controller_status")[-1].mode == "pid"


def test_bag_with_the_intruder_holds_the_same_loop_data_as_without(runs):
    a = _loop_data(runs["a"].bag, runs["ns_a"])
    b = _loop_data(runs["b"].bag, runs["ns_b"])
    assert runs["a"].steps == runs["b"].steps
    assert runs["a"].missed_commands == runs["b"].missed_commands == 0      # lock-stepped throughout
    assert set(a) == set(b) == set(LOOP_TOPICS)
    for topic in LOOP_TOPICS:
        assert len(a[topic]) == len(b[topic]), topic
        # same header stamps, steps and payloads, bit for bit (the record times are the
        # recorder's receive times, which may fall a step later under load: not compared)
        diff = [(i, x[0], y[0], {k: (x[1][k], y[1][k]) for k in x[1] if x[1][k] != y[1][k]})
                for i, (x, y) in enumerate(zip(a[topic], b[topic])) if x[1] != y[1]]
        assert not diff, (topic, len(diff), diff[:3], runs["a"].missed_commands, runs["b"].missed_commands)
    steps = [f["step"] for _, f in a["displacement"]]
    assert steps == list(range(len(steps)))           # every step, none forged in between
    # the plant's periodic statuses (every status_every = 250 steps) agree too, but for the
    # counters of what was refused (it also publishes one on each refused call: extra ones)
    # (one per step: a refused call's status can fall on a multiple of 250 too: the first is kept)
    def periodic(ns, bag):
        out = {}
        for m in _statuses(bag, ns, "plant_status"):
            if m.step % 250 == 0 and m.step not in out:
                out[m.step] = (m.step, m.state, m.missed_inputs, m.stale_inputs, m.rejected_inputs,
                               m.rejected_speed_commands, m.holding, m.at_bias, m.effective_voltage.tolist())
        return list(out.values())
    pa, pb = periodic(runs["ns_a"], runs["a"].bag), periodic(runs["ns_b"], runs["b"].bag)
    assert pa == pb and len(pa) >= runs["a"].steps // 250


def test_counters_show_every_rejected_message(runs):
    """Each forgery is dropped by every node that reads its topic, and counted:
    valve_command by the valve node and the recorder, speed_command by the plant,
    displacement by the controller, the run-up node and the recorder, valve_state
    by the plant and the recorder, loop_peers by all five nodes."""
    a, b = runs["a"], runs["b"]
    assert b.foreign_messages == 0 and b.rejected_by == {"pairing": 0, "signature": 0, "replay": 0}
    cmd, speed, disp, state, peer = 3 * N, 2 * N, N, N, N
    expected = {"valve": cmd + peer, "recorder": cmd + disp + state + peer, "plant": speed + state + peer,
                "controller": disp + peer, "runup": disp + peer}
    assert a.foreign_messages == sum(expected.values()), (a.foreign_messages, a.rejected_by)
    # by cause: the stray commands fail the pairing at the valve node (the recorder checks
    # signatures only); the exact copies are replays; everything else fails its signature
    # (valve_command: valve node and recorder; speed_command: plant)
    assert a.rejected_by == {"pairing": N, "replay": 2 * N + N,
                             "signature": sum(expected.values()) - N - 3 * N}, a.rejected_by
    # ... and the statuses in the bag report them
    ns = runs["ns_a"]
    assert _statuses(a.bag, ns, "plant_status")[-1].foreign_messages == expected["plant"]
    assert _statuses(a.bag, ns, "controller_status")[-1].foreign_messages == expected["controller"]
    assert _statuses(a.bag, ns, "valve_state")[-1].foreign_messages == expected["valve"]


def _call(executor, cli, req):
    fut = cli.call_async(req)
    assert executor.spin_until(fut.done, 10.0)
    return fut.result()


def test_keyed_set_mode_serves_only_fresh_requests_signed_with_the_runs_key(tmp_path, executor, ros_context):
    from rcl_interfaces.srv import SetParameters
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from agb_common.loop_auth import LoopAuth, new_key, sign_request, write_key
    from agb_controller.controller_node import ControllerNode
    from agb_msgs.srv import SetControllerMode
    key = write_key(tmp_path / "loop.key")
    ctrl = ControllerNode(context=ros_context, namespace="/keyed", parameter_overrides=[
        Parameter("loop_key_file", value=str(tmp_path / "loop.key"))])
    assert ctrl.link.authenticated
    probe = Node("probe", context=ros_context, namespace="/keyed")
    cli = probe.create_client(SetControllerMode, "set_mode")
    par = probe.create_client(SetParameters, "controller/set_parameters")
    executor.add_node(ctrl)
    executor.add_node(probe)
    assert executor.spin_until(lambda: cli.service_is_ready() and par.service_is_ready(), 10.0)
    auth, srv = LoopAuth(key), "/keyed/set_mode"
    r = _call(executor, cli, SetControllerMode.Request(mode="off"))
    assert not r.success and "unsigned request" in r.message
    r = _call(executor, cli, sign_request(LoopAuth(new_key()), srv, SetControllerMode.Request(mode="off"), 0))
    assert not r.success and "bad signature" in r.message
    r = _call(executor, cli, sign_request(auth, "/other/set_mode", SetControllerMode.Request(mode="off"), 0))
    assert not r.success and "bad signature" in r.message                 # signed for another service
    req = sign_request(auth, srv, SetControllerMode.Request(mode="off"), 0)
    r = _call(executor, cli, req)
    assert r.success and ctrl.mode == "off"
    r = _call(executor, cli, sign_request(auth, srv, SetControllerMode.Request(mode="p"), 0))
    assert r.success and ctrl.mode == "p"
    r = _call(executor, cli, req)                                          # the "off" request again
    assert not r.success and "replayed" in r.message and ctrl.mode == "p"
    res = _call(executor, par, SetParameters.Request(
        parameters=[Parameter("mode", value="off").to_parameter_msg()])).results[0]
    assert not res.successful and "read-only" in res.reason and ctrl.mode == "p"
    assert ctrl.calls.refused == 5


def test_unauthenticated_impact_topic_takes_only_the_paired_runup_or_allowed_callers(executor, ros_context):
    """Without a key (pairing by tags): an `impact` message hits the disc only when it
    names the plant's session and comes from an allowed sender; the rest is counted."""
    from loop_peers import FakePeer
    from rclpy.parameter import Parameter

    from agb_common.qos import EVENT_PUB
    from agb_msgs.msg import ImpactForce, LoopTag
    from agb_plant_sim.plant_node import PlantNode
    plant = PlantNode(context=ros_context, namespace="/imp", parameter_overrides=[
        Parameter("overrides", value=["model=equivalent_2dof"]), Parameter("lockstep", value=False),
        Parameter("allowed_callers", value=["00000000000000cd"])])
    assert not plant.link.authenticated
    peer = FakePeer(ros_context, "recorder", namespace="/imp")
    pub = peer.pub(ImpactForce, "impact", EVENT_PUB)
    executor.add_node(plant)
    executor.add_node(peer.node)
    assert executor.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0)
    s = plant.link.session
    for tag in (LoopTag(sender=0xEE, session=s), LoopTag(sender=0xCD, session=s + 1), LoopTag(sender=0xCD)):
        pub.publish(ImpactForce(step=1, fx=10.0, tag=tag))
    assert executor.spin_until(lambda: plant.foreign == 3, 10.0)
    assert plant.impact is None
    pub.publish(ImpactForce(step=1, fx=10.0, tag=LoopTag(sender=0xCD, session=s)))
    assert executor.spin_until(lambda: plant.impact is not None, 10.0)
    assert plant.foreign == 3


def test_agb_key_new_writes_a_private_key_once(tmp_path, capsys):
    import stat as st

    from agb_tools.cli import main
    p = tmp_path / "loop.key"
    assert main(["key", "new", str(p)]) == 0
    assert st.S_IMODE(p.stat().st_mode) == 0o600 and len(bytes.fromhex(p.read_text())) == 32
    assert "loop_key_file:=" in capsys.readouterr().out
    assert main(["key", "new", str(p)]) == 2                 # never overwritten
    assert "never overwritten" in capsys.readouterr().err


def test_node_with_a_key_file_readable_by_others_exits_2_with_one_line(tmp_path):
    import shutil
    p = tmp_path / "loop.key"
    p.write_text("ab" * 32)
    os.chmod(p, 0o644)
    exe = shutil.which("agb-valve-node", path=str(Path(sys.executable).parent))
    r = subprocess.run([exe, "--ros-args", "-p", f"loop_key_file:={p}"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    err = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert err == [f"error: node /valve: parameter loop_key_file: loop key file {p} is accessible by group "
                   f"or others (mode 0644): chmod 600 {p}"]


def test_keyed_link_refuses_to_check_a_bare_tag(tmp_path, ros_context):
    """A node that passes only the tag cannot have its signature checked: in a keyed
    loop that is a programming error, raised, not a silent drop of every message."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from agb_common.loop_auth import write_key
    from agb_common.loop_link import LoopLink
    from agb_msgs.msg import DiscDisplacement
    write_key(tmp_path / "k")
    node = Node("bare", context=ros_context, parameter_overrides=[
        Parameter("loop_key_file", value=str(tmp_path / "k"))])
    try:
        link = LoopLink(node, "controller", upstream_role="plant")
        m = DiscDisplacement()
        with pytest.raises(TypeError, match="needs the message and its topic"):
            link.accepts(m.tag)
        with pytest.raises(TypeError, match="needs the message and its topic"):
            link.accepts(m)
        assert link.accepts(m, "displacement") is False and link.foreign == 1    # not paired
    finally:
        node.destroy_node()

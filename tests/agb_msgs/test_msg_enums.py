"""Message enums as constants in agb_msgs (``ControllerStatus.MODE_*``,
``PlantStatus.STATE_*`` / ``VALVE_SOURCE_*``, ``LoopPeer.ROLE_*`` / ``STATE_*``,
``ModalEstimate.WHIRL_*``, ``SetControllerMode`` ``MODE_*``): every constant
round-trips through CDR (rclpy and rosbags), equals the value the code uses,
an unknown value is refused with a clear error, and a bag written with the
definitions from before the constants still reads, analyses and plays."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

#: (message class path, field, constant prefix)
ENUMS = [("agb_msgs/msg/ControllerStatus", "mode", "MODE"),
         ("agb_msgs/msg/PlantStatus", "state", "STATE"),
         ("agb_msgs/msg/PlantStatus", "valve_source", "VALVE_SOURCE"),
         ("agb_msgs/msg/LoopPeer", "role", "ROLE"),
         ("agb_msgs/msg/LoopPeer", "state", "STATE"),
         ("agb_msgs/msg/ModalEstimate", "whirl", "WHIRL")]
#: a constant line of a .msg/.srv file: TYPE NAME=VALUE
CONSTANT = re.compile(r"^\s*[a-z][\w/]*\s+[A-Z][A-Z0-9_]*\s*=.*$")


def _cls(path):
    from agb_common.ros_common import message_type
    return message_type(path)


def test_every_constant_round_trips_through_cdr_and_is_the_value_the_code_uses():
    from rclpy.serialization import deserialize_message, serialize_message

    from agb_common.loop_link import ROLES
    from agb_common.ros_common import enum_values
    from agb_controller.pid import MODES
    from agb_msgs.srv import SetControllerMode
    from agb_tools.bag import typestore
    ts = typestore()
    n = 0
    for path, field, prefix in ENUMS:
        cls = _cls(path)
        values = enum_values(cls, prefix)
        assert len(set(values)) == len(values) >= 2, (path, prefix)
        rb = ts.types[path]
        for name in (k for k in vars(cls) if k.startswith(prefix + "_") and k[len(prefix) + 1:].isupper()):
            assert getattr(rb, name) == getattr(cls, name), name        # rosbags reads the same constants
        for v in values:
            # (ModalEstimate with its arrays filled: Fast-CDR pads an empty float64[] in a way rosbags
            # refuses, ROS_ENV.md)
            msg = cls(**({field: v} if field != "whirl" else
                         {"whirl": [v, v], "natural_frequency": [120.0, 140.0], "damping_ratio": [0.05, 0.06]}))
            raw = serialize_message(msg)
            back = deserialize_message(raw, cls)
            assert getattr(back, field) == getattr(msg, field)
            assert getattr(ts.deserialize_cdr(raw, path), field) == getattr(msg, field)
            n += 1
    assert n >= 20
    # the values the code uses are the constants
    assert MODES == enum_values(_cls("agb_msgs/msg/ControllerStatus"), "MODE") \
        == enum_values(SetControllerMode.Request, "MODE")
    assert ROLES == enum_values(_cls("agb_msgs/msg/LoopPeer"), "ROLE")
    assert enum_values(_cls("agb_msgs/msg/PlantStatus"), "VALVE_SOURCE") == ("node", "internal")
    from agb_identification.grey_box import modes  # a gyroscopic 2-DOF rotor: both whirls
    labels = modes(np.eye(2), np.array([[1.0, 40.0], [-40.0, 1.0]]), np.diag([4e4, 5e4]), omega=100.0)[4]
    assert {"forward", "backward"} <= set(labels) <= set(enum_values(_cls("agb_msgs/msg/ModalEstimate"), "WHIRL"))
    assert modes(np.eye(2), np.eye(2), np.diag([4e4, 5e4]), omega=0.0)[4] == ["", ""]


def test_an_unknown_value_is_refused_with_a_clear_error(executor, ros_context):
    from agb_common.loop_link import LoopLink
    from agb_common.ros_common import check_enum
    from agb_controller.controller_node import ControllerNode
    from agb_msgs.msg import LoopPeer, LoopTag, PlantStatus
    from agb_msgs.srv import SetControllerMode
    with pytest.raises(ValueError, match=r"plant state 'stopped' is not one of PlantStatus\.STATE_\*: "
                                         r"waiting, running, degraded, done$"):
        check_enum(PlantStatus, "STATE", "stopped", "plant state")
    # the controller refuses an unknown mode (service and parameter) naming the valid ones
    ctrl = ControllerNode(context=ros_context, namespace="/enum",
                          parameter_overrides=[Parameter("allowed_callers", value=["*"])])
    executor.add_node(ctrl)
    res = ctrl.set_parameters([Parameter("mode", value="turbo")])[0]
    assert not res.successful and "mode: must be one of off, p, pid, lqr, pid_retuned, lqr_scheduled; got 'turbo'" \
        in res.reason
    cli = Node("enum_client", context=ros_context, namespace="/enum")
    executor.add_node(cli)
    c = cli.create_client(SetControllerMode, "set_mode")
    assert executor.spin_until(c.service_is_ready, 30.0)
    fut = c.call_async(SetControllerMode.Request(mode="turbo"))
    assert executor.spin_until(fut.done, 30.0)
    r = fut.result()
    assert not r.success and "got 'turbo'" in r.message and r.previous_mode == ctrl.mode == "pid"
    # a loop node ignores a LoopPeer with a role or state outside LoopPeer's constants
    node = Node("enum_peer", context=ros_context, namespace="/enum")
    executor.add_node(node)
    link = LoopLink(node, "runup", upstream_role="plant")
    with pytest.raises(ValueError, match="loop state 'resting' is not one of LoopPeer.STATE_"):
        link.announce("resting")
    with pytest.raises(ValueError, match="loop role 'hammer' is not one of LoopPeer.ROLE_"):
        LoopLink(Node("enum_bad", context=ros_context), "hammer", upstream_role="plant")
    from agb_common.qos import STATE_PUB
    pub = cli.create_publisher(LoopPeer, "loop_peers", STATE_PUB)
    pub.publish(LoopPeer(role="intruder", node="/enum/x", state="ready", tag=LoopTag(sender=11, session=5)))
    pub.publish(LoopPeer(role="plant", node="/enum/y", state="ritual", tag=LoopTag(sender=12, session=5)))
    pub.publish(LoopPeer(role="recorder", node="/enum/z", state="ready", tag=LoopTag(sender=13, session=5)))
    assert executor.spin_until(lambda: 13 in link.peers, 20.0)
    assert 11 not in link.peers and 12 not in link.peers and link.session == 0   # the bad plant was not joined


def _old_definitions():
    """agb_msgs' .msg texts as they were before the constants: the installed files
    without their constant lines (the constants were added to unchanged fields)."""
    from agb_tools.bag import _agb_msg_files
    old = {}
    for f in _agb_msg_files():
        text = f.read_text()
        old[f"agb_msgs/msg/{f.stem}"] = "\n".join(ln for ln in text.splitlines() if not CONSTANT.match(ln))
    return old


@pytest.fixture(scope="module")
def old_bag(tmp_path_factory):
    """A run-up-like bag (1X response of 10 um on a 1,500 -> 3,000 rpm ramp, statuses)
    written with rosbags from the pre-constant definitions, as main wrote them before."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from agb_tools.bag import new_message
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in _old_definitions().items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    path = tmp_path_factory.mktemp("old") / "runup_old"
    dt, n, amp = 2e-4, 12_500, 10e-6
    rpm = np.linspace(1500.0, 3000.0, n)
    omega = rpm * 2 * np.pi / 60
    angle = np.cumsum(omega) * dt
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(f"/old/{t}", f"agb_msgs/msg/{ty}", typestore=ts)
                 for t, ty in (("displacement", "DiscDisplacement"), ("speed", "RotorSpeed"),
                               ("controller_status", "ControllerStatus"), ("plant_status", "PlantStatus"))}

        def header(k):
            t = k * dt
            return new_message(ts, "std_msgs/msg/Header", stamp=new_message(
                ts, "builtin_interfaces/msg/Time", sec=int(t), nanosec=int(round((t - int(t)) * 1e9))), frame_id="disc")
        for k in range(n):
            t_ns = int(round(k * dt * 1e9))
            d = new_message(ts, "agb_msgs/msg/DiscDisplacement", header=header(k), step=k,
                            x=amp * np.cos(angle[k]), y=amp * np.sin(angle[k]))
            s = new_message(ts, "agb_msgs/msg/RotorSpeed", header=header(k), step=k, omega=omega[k],
                            angle=float(np.mod(angle[k], 2 * np.pi)))
            w.write(conns["displacement"], t_ns, ts.serialize_cdr(d, "agb_msgs/msg/DiscDisplacement"))
            w.write(conns["speed"], t_ns, ts.serialize_cdr(s, "agb_msgs/msg/RotorSpeed"))
            if k % 500 == 0:
                c = new_message(ts, "agb_msgs/msg/ControllerStatus", header=header(k), step=k, mode="pid")
                w.write(conns["controller_status"], t_ns, ts.serialize_cdr(c, "agb_msgs/msg/ControllerStatus"))
        p = new_message(ts, "agb_msgs/msg/PlantStatus", header=header(n - 1), step=n - 1, state="done",
                        valve_source="node")
        w.write(conns["plant_status"], int(round((n - 1) * dt * 1e9)),
                ts.serialize_cdr(p, "agb_msgs/msg/PlantStatus"))
    return path


def test_a_bag_from_before_the_constants_reads_analyses_and_plays(old_bag, executor, ros_context):
    from agb_msgs.msg import ControllerStatus
    from agb_tools.bag import BagReader
    # the bag carries the old definitions (no constants); reading uses them, not the installed ones
    with BagReader(old_bag) as r:
        assert r.topics["/old/controller_status"] == "agb_msgs/msg/ControllerStatus"
        modes = {m.mode for _, _, m in r.decoded(["/old/controller_status"])}
        assert modes == {"pid"} and not hasattr(r.typestore.types["agb_msgs/msg/ControllerStatus"], "MODE_PID")
    # constants do not enter the RIHS01 type hash (REP-2011: the type description holds the fields):
    # the old definitions hash as the installed build (rclpy's, share/agb_msgs/msg/*.json) does
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    old_ts = get_typestore(Stores.ROS2_JAZZY)
    for name, text in _old_definitions().items():
        old_ts.register(get_types_from_msg(text, name))
    share = Path(get_package_share_directory("agb_msgs")) / "msg"
    for path, _, _ in ENUMS:
        stem = path.rsplit("/", 1)[1]
        built = json.loads((share / f"{stem}.json").read_text())["type_hashes"][0]["hash_string"]
        assert old_ts.hash_rihs01(path) == built, path
        assert not any(CONSTANT.match(ln) for ln in _old_definitions()[path].splitlines())
        assert any(CONSTANT.match(ln) for ln in (share / f"{stem}.msg").read_text().splitlines())
    env = dict(os.environ)

    def agb(*args):
        p = subprocess.run([sys.executable, "-m", "agb_tools", *args, "--json"], capture_output=True, text=True,
                           env=env, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        return json.loads(p.stdout)
    info = agb("bag", "info", str(old_bag))
    assert info["complete"] and info["status"] == "complete; no step gaps"
    assert {t["topic"]: t["count"] for t in info["topics"]}["/old/displacement"] == 12_500
    an = agb("analyze", "--bag", str(old_bag), "--no-plot", "--out", str(old_bag.parent / "an"))
    assert an["namespace"] == "/old" and an["peak_radial_m"] == pytest.approx(10e-6, rel=1e-3)
    # played with the installed (new) types: the old bytes decode, the values are the constants
    got = []
    sub = Node("old_sub", context=ros_context)
    executor.add_node(sub)
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    sub.create_subscription(ControllerStatus, "/old/controller_status", got.append, qos)
    proc = subprocess.Popen([sys.executable, "-m", "agb_tools", "bag", "play", str(old_bag), "--json", "--wait",
                             "60", "--rate", "0", "--topics", "/old/controller_status"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline and not (proc.poll() is not None and len(got) >= 25):
            executor.spin_once(timeout_sec=0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert len(got) == 25 and all(m.mode == ControllerStatus.MODE_PID for m in got)
    assert [m.step for m in got] == list(range(0, 12_500, 500))

"""Every agb_msgs type goes through the middleware: published by one node,
received by another, spun by a real executor; services answer."""
from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.node import Node

pytestmark = pytest.mark.ros

MSG_DIR = Path(__file__).resolve().parents[2] / "agb_msgs" / "msg"
MSGS = sorted(p.stem for p in MSG_DIR.glob("*.msg"))


def test_all_message_files_are_built():
    import agb_msgs.msg as m
    import agb_msgs.srv as s
    for name in MSGS:
        assert hasattr(m, name), name
    for name in (p.stem for p in (MSG_DIR.parent / "srv").glob("*.srv")):
        assert hasattr(s, name), name


@pytest.mark.parametrize("name", MSGS)
def test_publish_and_receive(name, executor, ros_context):
    import agb_msgs.msg as m
    cls = getattr(m, name)
    msg = cls()
    if hasattr(msg, "header"):             # LoopTag (carried inside the others) has none
        msg.header.frame_id = "disc"
        msg.header.stamp.sec = 7
    for field, kind in cls.get_fields_and_field_types().items():     # fill numbers with a marker
        if kind == "double":
            setattr(msg, field, 1.25e-6)
        elif kind.startswith("double["):
            setattr(msg, field, [1.25e-6] * int(kind[7:-1]))
        elif kind == "sequence<double>":
            setattr(msg, field, [120.0, 140.0])
        elif kind == "sequence<string>":
            setattr(msg, field, ["backward", "forward"])
    got = []
    a, b = Node("pub", context=ros_context), Node("sub", context=ros_context)
    b.create_subscription(cls, "probe", got.append, 10)
    pub = a.create_publisher(cls, "probe", 10)
    executor.add_node(a)
    executor.add_node(b)
    assert executor.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    pub.publish(msg)
    assert executor.spin_until(lambda: got, 5.0), f"{name} not received"
    assert got[0] == msg


def test_set_controller_mode_service(executor, ros_context):
    from rclpy.parameter import Parameter

    from agb_controller.controller_node import ControllerNode
    from agb_msgs.msg import LoopTag
    from agb_msgs.srv import SetControllerMode
    # unauthenticated loop (no key): callers are the paired run-up node or allowed_callers
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter("allowed_callers", value=["00000000000000ab"])])
    client_node = Node("client", context=ros_context)
    cli = client_node.create_client(SetControllerMode, "set_mode")
    executor.add_node(ctrl)
    executor.add_node(client_node)
    assert executor.spin_until(cli.service_is_ready, 5.0)
    fut = cli.call_async(SetControllerMode.Request(mode="p"))            # a stray caller
    assert executor.spin_until(fut.done, 5.0)
    assert not fut.result().success and "allowed_callers" in fut.result().message and ctrl.mode == "pid"
    me = LoopTag(sender=0xAB)
    fut = cli.call_async(SetControllerMode.Request(mode="p", tag=me))
    assert executor.spin_until(fut.done, 5.0)
    assert fut.result().success and fut.result().previous_mode == "pid" and ctrl.mode == "p"
    fut = cli.call_async(SetControllerMode.Request(mode="warp", tag=me))
    assert executor.spin_until(fut.done, 5.0)
    assert not fut.result().success and "warp" in fut.result().message and ctrl.mode == "p"

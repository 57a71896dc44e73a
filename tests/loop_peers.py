"""Stand-ins for the peers of a node under test: test nodes that take part in
the start-up handshake (agb_common/loop_link.py) with a real LoopLink, so a
node accepts their messages exactly as it accepts its real peers'.

    plant = FakePeer(ctx, "plant", session=new_id())          # owns a session
    ctrl = FakePeer(ctx, "controller", upstream_role="plant")  # joins it
    ctrl.pub(ValveCommand, "valve_command").publish(ValveCommand(step=0, tag=ctrl.tag))
"""
from __future__ import annotations

from rclpy.node import Node

from agb_common.loop_link import LoopLink, new_id
from agb_common.qos import STREAM_PUB, STREAM_SUB

__all__ = ["FakePeer", "new_id", "wait_paired"]


class FakePeer:
    def __init__(self, ctx, role: str, upstream_role: str | None = None, session: int = 0,
                 name: str | None = None, namespace: str = ""):
        self.node = Node(name or f"fake_{role}", context=ctx, namespace=namespace)
        self.link = LoopLink(self.node, role, upstream_role, session=session)
        self.got: dict[str, list] = {}

    @property
    def tag(self):
        return self.link.tag

    def pub(self, cls, topic: str, qos=STREAM_PUB):
        return self.node.create_publisher(cls, topic, qos)

    def sub(self, cls, topic: str, qos=STREAM_SUB) -> list:
        got = self.got.setdefault(topic, [])
        self.node.create_subscription(cls, topic, got.append, qos)
        return got

    def ready(self) -> None:
        self.link.announce("ready", "")


def wait_paired(executor, *pairs, timeout: float = 10.0) -> bool:
    """Spin until each (node_link, peer_link) pair has node paired with peer
    (same session, upstream = peer's sender)."""
    def ok():
        return all(a.session and a.session == b.session and a.upstream == b.sender for a, b in pairs)
    return executor.spin_until(ok, timeout)

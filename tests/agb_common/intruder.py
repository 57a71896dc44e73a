"""A hostile second process for the security tests (tests/agb_common/test_loop_security.py).

    python tests/agb_common/intruder.py NAMESPACE N

Joins the ROS domain of the run (ROS_DOMAIN_ID from the environment, no loop
key), listens to the run's topics in NAMESPACE, and as soon as it has seen
genuine messages of the loop (so it can copy their tags: sender, session and
MAC) publishes N forgeries of each kind below. Prints JSON lines:
``{"ready": ...}`` when its node is up, ``{"sent": {...}, "step": k}`` when
every forgery is acknowledged by the readers (k = the last genuine step it had
seen).

Forgeries (each counted by the loop's nodes, see the test):
  cmd_stray     valve_command, made-up sender/session
  cmd_copied    valve_command, the controller's tag copied, another command
  cmd_replay    valve_command, a genuine message sent again unchanged
  speed_copied  speed_command, the run-up's tag copied, another speed
  speed_replay  speed_command, the genuine one sent again
  disp_copied   displacement, the plant's tag copied, a 100 um displacement
  state_copied  valve_state, the valve node's tag copied, injectors slammed
  peer_forged   loop_peers, a "ready" controller in the run's session
then, with the run-up node's tag copied: set_mode("off") and trigger_impact
(50 N) calls, and a ``ros2 param set controller mode off`` (SetParameters).
"""
from __future__ import annotations

import copy
import json
import os
import secrets
import sys
import time

os.environ.setdefault("HOME", "/tmp")

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from agb_msgs.msg import DiscDisplacement, LoopPeer, LoopTag, SpeedCommand, ValveCommand, ValveState

REL = ReliabilityPolicy.RELIABLE
# the intruder's writers keep everything, so every forgery reaches every reader (and is counted)
PUB = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=REL)
PUB_TL = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=REL,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
SUB = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=REL)
SUB_TL = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=REL,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def say(**kw):
    print(json.dumps(kw), flush=True)


def main() -> int:
    ns, n = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = Node("visitor", namespace=ns)
    seen: dict[str, object] = {}
    last_step = [0]

    def keep(name):
        def cb(msg):
            if name not in seen:
                seen[name] = copy.deepcopy(msg)
            if name == "disp" and msg.x != 1e-4:           # a genuine one, not our own forgery
                last_step[0] = max(last_step[0], msg.step)
        return cb

    node.create_subscription(DiscDisplacement, "displacement", keep("disp"), SUB)
    node.create_subscription(ValveCommand, "valve_command", keep("cmd"), SUB)
    node.create_subscription(ValveState, "valve_state", keep("state"), SUB)
    node.create_subscription(SpeedCommand, "speed_command", keep("speed"), SUB_TL)
    pubs = {"cmd": node.create_publisher(ValveCommand, "valve_command", PUB),
            "speed": node.create_publisher(SpeedCommand, "speed_command", PUB_TL),
            "disp": node.create_publisher(DiscDisplacement, "displacement", PUB),
            "state": node.create_publisher(ValveState, "valve_state", PUB),
            "peer": node.create_publisher(LoopPeer, "loop_peers", PUB_TL)}
    say(ready=True)
    t_end = time.monotonic() + 120
    while not all(k in seen for k in ("disp", "cmd", "state", "speed")):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > t_end:
            say(error=f"no genuine messages seen, have {sorted(seen)}")
            return 1
    g = seen
    k0 = g["disp"].step
    sent = {}

    def fake_tag():
        return LoopTag(sender=secrets.randbits(63) + 1, session=secrets.randbits(63) + 1)

    def burst(kind, pub, make):
        for i in range(n):
            pub.publish(make(i))
        sent[kind] = n

    burst("cmd_stray", pubs["cmd"], lambda i: ValveCommand(step=k0 + 2 + i, ux=4.0, uy=-4.0, tag=fake_tag()))

    def cmd_copied(i):
        m = copy.deepcopy(g["cmd"])
        m.step, m.ux = g["cmd"].step + 1 + i, 5.0
        return m
    burst("cmd_copied", pubs["cmd"], cmd_copied)
    burst("cmd_replay", pubs["cmd"], lambda i: g["cmd"])

    def speed_copied(i):
        m = copy.deepcopy(g["speed"])
        m.omega = 900.0 + i
        return m
    burst("speed_copied", pubs["speed"], speed_copied)
    burst("speed_replay", pubs["speed"], lambda i: g["speed"])

    def disp_copied(i):
        m = copy.deepcopy(g["disp"])
        m.step, m.x = k0 + 1 + i, 1e-4
        return m
    burst("disp_copied", pubs["disp"], disp_copied)

    def state_copied(i):
        m = copy.deepcopy(g["state"])
        m.step = g["state"].step + 1 + i
        m.effective_voltage = [10.0, 0.0, 10.0, 0.0]
        return m
    burst("state_copied", pubs["state"], state_copied)

    def peer(i):
        m = LoopPeer(role="controller", node=f"{ns}/controller", state="ready", upstream=g["disp"].tag.sender)
        m.tag = LoopTag(sender=secrets.randbits(63) + 1, session=g["disp"].tag.session)
        return m
    burst("peer_forged", pubs["peer"], peer)
    for p in pubs.values():
        p.wait_for_all_acked()
    rclpy.spin_once(node, timeout_sec=0.0)
    say(sent=sent, step=last_step[0], first_step=k0)

    # service calls and a parameter change, with the run-up node's tag copied (sender, session, MAC)
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from agb_msgs.srv import SetControllerMode, TriggerImpact
    runup_tag = g["speed"].tag
    clients = {"set_mode": node.create_client(SetControllerMode, "set_mode"),
               "trigger_impact": node.create_client(TriggerImpact, "trigger_impact"),
               "set_parameters": node.create_client(SetParameters, "controller/set_parameters")}
    for c in clients.values():
        while not c.wait_for_service(timeout_sec=0.1):
            if time.monotonic() > t_end:
                say(error="services not found")
                return 1
    futs = []
    for _ in range(n_calls := 5):
        futs.append(("set_mode", clients["set_mode"].call_async(
            SetControllerMode.Request(mode="off", tag=copy.deepcopy(runup_tag)))))
        futs.append(("trigger_impact", clients["trigger_impact"].call_async(
            TriggerImpact.Request(fx=50.0, fy=0.0, duration=1e-3, tag=copy.deepcopy(runup_tag)))))
    futs.append(("set_parameters", clients["set_parameters"].call_async(
        SetParameters.Request(parameters=[Parameter("mode", value="off").to_parameter_msg()]))))
    while not all(f.done() for _, f in futs):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > t_end:
            say(error="no answers to the service calls")
            return 1
    answers = []
    for name, f in futs:
        r = f.result()
        if name == "set_parameters":
            answers.append([name, r.results[0].successful, r.results[0].reason])
        else:
            answers.append([name, bool(getattr(r, "success", getattr(r, "accepted", False))), r.message])
    rclpy.spin_once(node, timeout_sec=0.0)
    say(calls=answers, step=last_step[0], n_calls=n_calls)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

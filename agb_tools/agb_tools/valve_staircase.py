"""The staircase test of thesis Fig. 2.9 through the node graph (issue 15).

A stand-in controller publishes ``valve_command`` with the Fig. 2.9 staircase
on the bottom stack (0 -> 10 -> 0 V: ``ux = level - bias``; the left stack
gets the same through ``uy``), lock-stepped on the ``valve_state`` answers
read by a stand-in plant; the real ``valve_node`` (open loop:
``pd.enabled=false``, or with its local PD loop) sits in between, and the
real ``recorder_node`` writes both topics into a rosbag2 bag. The hysteresis
is then read from the bag alone (:func:`staircase_from_bag`): the settled
stack extension at the end of each stair, ascending and descending.

The stand-ins take part in the start-up handshake (loop_link.py) as the
plant (session owner) and the controller, so the valve node answers them as
it answers a run's peers; the first command goes out only when every writer
has matched its readers (the recorder's included), so the bag holds every step.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["run_staircase", "staircase_from_bag", "staircase_commands", "plot_staircases"]

TOPICS = {"valve_command": "agb_msgs/msg/ValveCommand", "valve_state": "agb_msgs/msg/ValveState"}


def staircase_commands(step_v: float, dwell: float, bias: float = 5.0, u_max: float = 10.0,
                       dt: float = 2e-4) -> tuple[np.ndarray, np.ndarray, int]:
    """(levels, ux per step, steps per level): the Fig. 2.9 staircase on the
    bottom stack as differential commands ux = level - bias."""
    from agb_plant_sim.piezo_valve import staircase_levels
    levels = staircase_levels(u_max, step_v)
    nd = max(1, int(round(dwell / dt)))
    return levels, np.repeat(levels, nd) - bias, nd


def run_staircase(bag: str | Path, closed_loop: bool, step_v: float = 1.0, dwell: float = 0.02,
                  namespace: str = "/valve_staircase", valve_overrides: list[str] | None = None,
                  timeout: float = 600.0) -> dict:
    """Drive the valve node with the staircase and record the bag; returns the
    levels, steps per level and the commands sent."""
    import rclpy
    from rclpy.node import Node

    from agb_common.loop_link import LoopLink, new_id
    from agb_common.qos import STREAM_PUB, STREAM_SUB
    from agb_common.ros_common import make_executor
    from agb_msgs.msg import ValveCommand, ValveState  # type: ignore[attr-defined]
    from agb_plant_sim.valve_node import ValveNode
    from agb_tools.recorder_node import RecorderNode

    P = rclpy.parameter.Parameter
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    nodes: list[Node] = []
    try:
        ov = [*(valve_overrides or []), f"pd.enabled={'true' if closed_loop else 'false'}"]
        valve = ValveNode(context=ctx, namespace=namespace, parameter_overrides=[P("overrides", value=ov)])
        nodes.append(valve)
        bias = valve.params.float("pairing.bias")
        u_max = valve.params.float("piezo.u_max", positive=True)
        dt = valve.params.float("pd.sample_time", positive=True) * valve.valves.steps_per_command
        levels, ux, nd = staircase_commands(step_v, dwell, bias, u_max, dt)

        plant = Node("staircase_plant", context=ctx, namespace=namespace)
        plant_link = LoopLink(plant, "plant", upstream_role="valve", session=new_id())
        answered = [-1]

        def on_state(msg: ValveState) -> None:
            if plant_link.accepts(msg.tag):
                answered[0] = max(answered[0], int(msg.step))
        plant.create_subscription(ValveState, "valve_state", on_state, STREAM_SUB)
        nodes.append(plant)
        ctrl = Node("staircase_controller", context=ctx, namespace=namespace)
        ctrl_link = LoopLink(ctrl, "controller", upstream_role="plant")
        pub = ctrl.create_publisher(ValveCommand, "valve_command", STREAM_PUB)
        nodes.append(ctrl)
        rec = RecorderNode(bag=str(bag), topics=list(TOPICS), types=TOPICS, context=ctx, namespace=namespace,
                           parameter_overrides=[P("overwrite", value=True)])
        nodes.append(rec)
        ex = make_executor(ctx)
        for n in nodes:
            ex.add_node(n)

        def ready() -> bool:
            # valve paired with this controller, every writer matched with its readers
            # (the recorder reads both topics; the stand-in plant reads valve_state)
            return (valve.link.upstream == ctrl_link.sender and valve.link.session == plant_link.session
                    and ctrl_link.session == plant_link.session
                    and pub.get_subscription_count() >= 2 and valve.pub.get_subscription_count() >= 2
                    and all(rec.resolve_topic_name(t) in rec._subs for t in TOPICS))

        deadline = time.monotonic() + timeout
        while not ready():
            if time.monotonic() > deadline:
                raise RuntimeError("valve staircase: the nodes did not find each other")
            ex.spin_once(timeout_sec=0.05)
        ctrl_link.announce("ready", "")
        for k, u in enumerate(ux):
            msg = ValveCommand(step=k, ux=float(u), uy=float(u), tag=ctrl_link.tag)
            msg.header.frame_id = "valves"
            pub.publish(msg)
            while answered[0] < k:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"valve staircase: no answer to step {k}")
                ex.spin_once(timeout_sec=0.05)
        # the recorder's last messages
        while rec.writer.counts.get(rec.resolve_topic_name("valve_state"), 0) < ux.size \
                or rec.writer.counts.get(rec.resolve_topic_name("valve_command"), 0) < ux.size:
            if time.monotonic() > deadline:
                break
            ex.spin_once(timeout_sec=0.05)
        return {"levels": levels, "steps_per_level": nd, "ux": ux, "bias": bias, "u_max": u_max,
                "travel": valve.valves.prm.travel, "bag": Path(bag)}
    finally:
        for n in reversed(nodes):
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def staircase_from_bag(bag: str | Path, namespace: str = "/valve_staircase", stack: int = 0) -> dict:
    """From the bag alone: per step the bottom stack's command voltage and
    extension; per stair the settled extension (the last sample of the stair,
    the stairs found from the recorded commands)."""
    from agb_tools.bag import read_bag
    ns = namespace.rstrip("/")
    recs = read_bag(bag, [f"{ns}/valve_command", f"{ns}/valve_state"])
    st = recs[f"{ns}/valve_state"]
    steps = np.array([m.step for _, m in st])
    cmd_v = np.array([m.command[stack] for _, m in st])
    pos = np.array([m.position[stack] for _, m in st])
    eff = np.array([m.effective_voltage[stack] for _, m in st])
    ends = np.flatnonzero(np.r_[np.diff(cmd_v) != 0, True])      # last step of each stair
    return {"step": steps, "command_v": cmd_v, "position": pos, "effective_voltage": eff,
            "levels": cmd_v[ends], "settled": pos[ends],
            "n_commands": len(recs[f"{ns}/valve_command"])}


def plot_staircases(path: str | Path, ol: dict, cl: dict, w_ol: float, w_cl: float, travel: float,
                    u_max: float = 10.0) -> Path:
    """Fig. 2.9 from the bags: settled extension against the stair voltage,
    open loop and with the PD loop, plus every recorded sample (thin)."""
    from agb_tools.figures import hysteresis_axes, save_figure
    from agb_tools.plotting import pyplot
    plt = pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    um = 1e6
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.plot(ol["command_v"], ol["position"] * um, color="C0", lw=0.5, alpha=0.4)
    ax.plot(cl["command_v"], cl["position"] * um, color="C3", lw=0.5, alpha=0.4)
    hysteresis_axes(ax, ol, cl, w_ol, w_cl, u_max, travel, source=", from the bag",
                    xlabel="Input voltage (bottom stack command) [V]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Piezo valve hysteresis through valve_node (cf. thesis Fig. 2.9)")
    save_figure(fig, path, dpi=120)
    return path

"""ROS 2 node for the four piezo injector valves.

Subscribes ``valve_command`` (agb_msgs/ValveCommand) and answers *every*
command with one ``valve_state`` (agb_msgs/ValveState): the command is
applied for ``node.steps_per_command`` local-loop samples of
``pd.sample_time`` (default 1 × 0.2 ms, the controller's rate) and the state
at the end of that interval is published with the command's ``step`` and
header (stamp and frame copied; the node clock is used if the stamp is zero).

Non-finite ux/uy reject the command (warning, throttled; counted in
``rejected_commands``; the last valid command is held and a state is still
published). Out-of-range commands are clamped per stack and flagged in
``saturated``. Topic names are relative, so namespaces and remaps apply.

What the bearing model's Cd(u) should see per injector is the effective
voltage u_eff = 10 V × position / 45 µm (0 V open … 10 V closed), computed from
``position``; with the local PD on it equals ``command`` within ~0.5 % of 10 V.

Parameters: ``params_file`` (default ``"valve"``: agb_plant_sim/config/valve.yaml,
or a path) and ``overrides`` (list of ``KEY=VALUE`` strings applied on top).
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from agb_msgs.msg import ValveCommand, ValveState
from agb_plant_sim.params import load
from agb_plant_sim.piezo_valve import FourValves
from agb_plant_sim.ros_common import run_node

__all__ = ["ValveNode", "main"]


class ValveNode(Node):
    """Valve simulation node; ``**kwargs`` go to :class:`rclpy.node.Node`."""

    def __init__(self, node_name: str = "valve", **kwargs):
        super().__init__(node_name, **kwargs)
        self.declare_parameter("params_file", "valve")
        self.declare_parameter(
            "overrides", [""],
            ParameterDescriptor(type=ParameterType.PARAMETER_STRING_ARRAY,
                                description="KEY=VALUE overrides of the valve parameter file"))
        name = self.get_parameter("params_file").get_parameter_value().string_value
        overrides = [s for s in self.get_parameter("overrides")
                     .get_parameter_value().string_array_value if s.strip()]
        self.params = load(name or "valve", overrides)
        self.valves = FourValves.from_params(self.params)
        depth = self.params.int("node.qos_depth", lo=1, hi=100000)
        qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(ValveState, "valve_state", qos)
        self.sub = self.create_subscription(ValveCommand, "valve_command", self._on_command, qos)
        self.commands_received = 0
        self.get_logger().info(
            f"valve node: {self.params.source}, local PD "
            f"{'on' if self.valves.prm.pd_enabled else 'off'} at "
            f"{1.0 / self.valves.prm.sample_time:.0f} Hz, "
            f"{self.valves.steps_per_command} sample(s) per command")

    def _on_command(self, msg: ValveCommand) -> None:
        self.commands_received += 1
        st = self.valves.step(msg.ux, msg.uy)
        if st.rejected:
            self.get_logger().warning(
                f"rejected non-finite valve command (ux={msg.ux}, uy={msg.uy}) at step "
                f"{msg.step}; holding ux={st.ux:g}, uy={st.uy:g} "
                f"({st.rejected_commands} rejected so far)",
                throttle_duration_sec=1.0)
        out = ValveState()
        out.header.frame_id = msg.header.frame_id
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
            out.header.stamp = self.get_clock().now().to_msg()
        else:
            out.header.stamp = msg.header.stamp
        out.step = msg.step
        out.position = [float(x) for x in st.position]
        out.gap = [float(x) for x in st.gap]
        out.voltage = [float(x) for x in st.voltage]
        out.command = [float(x) for x in st.command]
        out.saturated = [bool(x) for x in st.saturated]
        out.rejected_commands = min(int(st.rejected_commands), 2**32 - 1)
        self.pub.publish(out)


def main(args=None) -> int:
    return run_node(ValveNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

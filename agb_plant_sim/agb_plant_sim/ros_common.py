"""Small helpers shared by the agb nodes (needs rclpy; the cores do not).

* :func:`run_node`: the ``main()`` of every node: init, spin until shutdown
  or until the node says it is done, clean up on SIGINT/SIGTERM.
* :func:`stamp`: a ``builtin_interfaces/Time`` from simulated seconds.
* :func:`message_type`: ``"pkg/msg/Name"`` -> message class.
* :func:`load_node_params`: the YAML parameter file named by the node's
  ``params_file`` / ``overrides`` ROS parameters.
"""
from __future__ import annotations

import importlib
import sys

import rclpy
from builtin_interfaces.msg import Time
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from agb_plant_sim.params import ParamError, Params, load

__all__ = ["run_node", "stamp", "message_type", "load_node_params"]


def stamp(t: float) -> Time:
    sec = int(t // 1)
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def message_type(name: str):
    """``"agb_msgs/msg/DiscDisplacement"`` -> the class (no rosidl_runtime_py in the wheels)."""
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def load_node_params(node, default_file: str) -> Params:
    """Declare ``params_file`` and ``overrides`` on ``node`` and load the file."""
    fname = node.declare_parameter("params_file", default_file).value
    overrides = node.declare_parameter("overrides", [""]).value
    return load(fname, [o for o in overrides if o])


def run_node(factory, args=None) -> int:
    """Create the node from ``factory()`` after ``rclpy.init`` and spin it.

    Returns 0 on a normal stop (Ctrl-C, SIGTERM, or ``node.done`` set),
    2 with a one-line message when the parameter file is bad.
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        try:
            node = factory()
        except ParamError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, "done", False):
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if rclpy.ok():
                    raise
                # SIGINT/SIGTERM shut the context down while a callback was
                # publishing: that is the normal way to stop
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

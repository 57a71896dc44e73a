"""Every parameter-file value is a ROS parameter (ros_common.load_node_params):
named by its YAML path, typed, read-only unless the node applies it at run
time; `--ros-args --params-file` and `-p` set it; a runtime gain change is
validated and applied or refused with a reason, and both are in the bag
(the accepted one as a parameter event, the refused one on /diagnostics)."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros


def test_file_values_are_declared_typed_and_read_only_unless_runtime(executor, ros_context):
    from agb_controller.controller_node import ControllerNode
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter("pid_retuned.kd", value=[130.0, 130.0]), Parameter("watchdog", value=0.2)])
    executor.add_node(ctrl)
    assert ctrl.params.floats("pid_retuned.kd", 2) == [130.0, 130.0] and ctrl.watchdog == 0.2
    assert list(ctrl.get_parameter("pid.kp").value) == ctrl.params.floats("pid.kp", 2)
    d = ctrl.describe_parameters(["sample_time", "pid.kd"])
    assert d[0].read_only and not d[1].read_only and "controller.yaml: sample_time" in d[0].description
    assert not ctrl.set_parameters([Parameter("sample_time", value=1e-3)])[0].successful     # needs a rebuild
    res = ctrl.set_parameters([Parameter("pid.kd", value=[10.0, 20.0, 30.0])])[0]
    assert not res.successful and "expected 2 values" in res.reason
    assert ctrl.set_parameters([Parameter("pid.kd", value=[12.0, 22.0])])[0].successful
    assert ctrl.ctrl.kd.tolist() == [12.0, 22.0] and ctrl.params.floats("pid.kd", 2) == [12.0, 22.0]   # in force
    assert ctrl.refused == 1 and "expected 2 values" in ctrl.last_refusal


def test_node_with_params_file_and_p_takes_a_gain_change_refuses_a_bad_one_both_in_the_bag(
        executor, ros_context, tmp_path):
    from rclpy.parameter_client import AsyncParameterClient

    from agb_tools.bag import read_bag
    from agb_tools.recorder_node import RecorderNode
    pf = tmp_path / "controller.yaml"
    pf.write_text("/pe/controller:\n  ros__parameters:\n    mode: pid_retuned\n    watchdog: 0.2\n"
                  "    pid_retuned:\n      kd: [130.0, 130.0]\n")
    proc = subprocess.Popen([sys.executable, "-m", "agb_controller.controller_node", "--ros-args", "-r",
                             "__ns:=/pe", "--params-file", str(pf), "-p", "pid_retuned.kp:=[-90000.0, -90000.0]"],
                            env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        rec = RecorderNode(bag=str(tmp_path / "bag"), topics=["/parameter_events", "/diagnostics"],
                           types={"/parameter_events": "rcl_interfaces/msg/ParameterEvent",
                                  "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}, context=ros_context)
        executor.add_node(rec)
        from rclpy.node import Node
        cli_node = Node("param_client", context=ros_context)
        executor.add_node(cli_node)
        client = AsyncParameterClient(cli_node, "/pe/controller")
        assert executor.spin_until(lambda: client.services_are_ready(), 60.0), proc.stderr
        fut = client.get_parameters(["mode", "watchdog", "pid_retuned.kd", "pid_retuned.kp"])
        assert executor.spin_until(fut.done, 20.0)
        vals = [v for v in fut.result().values]
        assert vals[0].string_value == "pid_retuned" and vals[1].double_value == 0.2      # --params-file
        assert list(vals[2].double_array_value) == [130.0, 130.0]                          # --params-file
        assert list(vals[3].double_array_value) == [-90000.0, -90000.0]                    # -p
        # wait on content, not on counts: watch what the recorder's callbacks take (each writes
        # first, then we look). The recorder subscribes on discovery; /diagnostics comes at 1 Hz.
        assert executor.spin_until(lambda: rec.writer.counts.get("/diagnostics", 0) >= 1
                                   and "/parameter_events" in rec._subs, 30.0)
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.serialization import deserialize_message
        events, warned = [], []

        def spy(topic, cls, seen, keep):
            sub = rec._subs[topic]
            written = sub.callback

            def cb(raw):
                written(raw)
                seen.extend(x for x in keep(deserialize_message(raw, cls)))
            sub.callback = cb
        spy("/parameter_events", ParameterEvent, events,
            lambda ev: [(p.name, list(p.value.double_array_value)) for p in ev.changed_parameters
                        if ev.node == "/pe/controller"])
        spy("/diagnostics", DiagnosticArray, warned,            # rclpy: level is a byte (bytes)
            lambda d: [s for s in d.status if s.name == "/pe/controller: controller" and s.level == b"\x01"
                       and "finite" in {kv.key: kv.value for kv in s.values}.get("last_refusal", "")])
        # an event published before the recorder's reader matched the controller's writer is lost
        # (volatile): the accepted change is idempotent, so it is repeated until it is in the bag
        for _ in range(5):
            good = client.set_parameters([Parameter("pid_retuned.kd", value=[140.0, 140.0])])
            assert executor.spin_until(good.done, 20.0) and good.result().results[0].successful
            if executor.spin_until(lambda: ("pid_retuned.kd", [140.0, 140.0]) in events, 5.0):
                break
        bad = client.set_parameters([Parameter("pid_retuned.kd", value=[math.nan, 140.0])])
        assert executor.spin_until(bad.done, 20.0)
        r = bad.result().results[0]
        assert not r.successful and "finite" in r.reason
        # the refusal's WARN reaches the bag (at once on the change of level, then at 1 Hz)
        assert executor.spin_until(lambda: bool(warned), 30.0)
        executor.remove_node(rec)
        rec.destroy_node()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    bag = read_bag(tmp_path / "bag")
    changes = [(p.name, list(p.value.double_array_value)) for _, ev in bag["/parameter_events"]
               if ev.node == "/pe/controller" for p in ev.changed_parameters]
    assert ("pid_retuned.kd", [140.0, 140.0]) in changes                    # accepted: a parameter event
    assert not any(v and math.isnan(v[0]) for _, v in changes)             # refused: no event ...
    warns = [{kv.key: kv.value for kv in s.values} for _, d in bag["/diagnostics"] for s in d.status
             if s.name == "/pe/controller: controller" and s.level == 1]
    assert any("pid_retuned.kd" in w["last_refusal"] and "finite" in w["last_refusal"] for w in warns)  # ... but this

"""Fault matrix, input rows (issue 9): bad numbers sent to real nodes over ROS 2.

Each test is one row: the input, what the node must do (refuse with a reason,
count it, keep running, lose nothing else), checked over the middleware with
the nodes spun by a real executor. The identifier rows use the known 2-DOF
model of tests/agb_identification/test_identifier_node.py, so a fit that still happens is checked
against the model's own modes.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.node import Node

from agb_identification.experiment import half_sine
from agb_identification.grey_box import modes, simulate
from agb_msgs.msg import DiscDisplacement, ImpactForce, RotorSpeed
from agb_msgs.srv import RunIdentification

pytestmark = pytest.mark.ros

DT = 2e-4
M = np.array([[7.0, 0.3], [0.3, 6.5]])
C = np.array([[700.0, 60.0], [-40.0, 650.0]])
K = np.array([[4.0e6, 1.5e5], [-1.0e5, 4.4e6]])
W = 3000 * math.pi / 30


def _stream(n_ref=150, n_win=600):
    """Reference, vertical and horizontal impact of the 2-DOF model at 3,000 rpm with
    a 1X run-out on the encoder angle (as tests/agb_identification/test_identifier_node.py)."""
    n = n_ref + 2 * n_win
    pulse = half_sine(50.0, 1e-3, DT)
    force = np.zeros((n, 2))
    force[n_ref:n_ref + pulse.size, 0] = pulse
    force[n_ref + n_win:n_ref + n_win + pulse.size, 1] = pulse
    angle = (1.0 + W * DT * np.arange(n)) % (2 * math.pi)
    y = simulate(M, C, K, force, DT) + 2e-6 * np.column_stack([np.cos(angle + 0.5), np.sin(angle + 0.5)])
    return y, angle, force, n_ref, n_win


class _Identifier:
    """An identifier node and a probe that feeds it samples and calls the service."""

    def __init__(self, executor, ctx):
        from agb_identification.identifier_node import IdentifierNode
        self.ex = executor
        from rclpy.parameter import Parameter
        self.node = IdentifierNode(context=ctx,   # the probe calls run_identification: anyone may
                                   parameter_overrides=[Parameter("allowed_callers", value=["*"])])
        self.probe = Node("probe", context=ctx)
        self.pub_d = self.probe.create_publisher(DiscDisplacement, "displacement", 100)
        self.pub_s = self.probe.create_publisher(RotorSpeed, "speed", 100)
        self.pub_f = self.probe.create_publisher(ImpactForce, "impact_force", 100)
        self.cli = self.probe.create_client(RunIdentification, "run_identification")
        self.sent = {"displacement": 0, "speed": 0, "impact_force": 0}
        executor.add_node(self.node)
        executor.add_node(self.probe)
        assert executor.spin_until(lambda: self.pub_d.get_subscription_count() > 0
                                   and self.pub_f.get_subscription_count() > 0
                                   and self.cli.service_is_ready())

    def send(self, y, angle, force, k0=0, skip=(), chunk=50, tag=None):
        """Publish samples k0.. (omitting the indices in ``skip``: lost samples; with
        ``tag``: as that run), spinning until the node has handled each chunk."""
        from agb_msgs.msg import LoopTag
        skip = set(skip)
        tag = tag if tag is not None else LoopTag()
        for a in range(0, y.shape[0], chunk):
            for j in range(a, min(a + chunk, y.shape[0])):
                k = k0 + j
                if np.any(force[j]):
                    self.publish(self.pub_f, ImpactForce(step=k, fx=float(force[j, 0]), fy=float(force[j, 1]),
                                                         tag=tag))
                if j not in skip:
                    self.publish(self.pub_s, RotorSpeed(step=k, omega=W, angle=float(angle[j]), tag=tag))
                    self.publish(self.pub_d, DiscDisplacement(step=k, x=float(y[j, 0]), y=float(y[j, 1]),
                                                              tag=tag))
            self.sync()

    def publish(self, pub, msg):
        pub.publish(msg)
        self.sent[pub.topic_name.rsplit("/", 1)[-1]] += 1

    def sync(self):
        """Spin until the node has handled every message published so far."""
        assert self.ex.spin_until(lambda: all(self.node.received[t] >= n for t, n in self.sent.items()))

    def run(self, window=0.0):
        fut = self.cli.call_async(RunIdentification.Request(window=window))
        assert self.ex.spin_until(fut.done, 20.0)
        return fut.result()


def _assert_model_modes(resp):
    assert resp.success, resp.message
    _, fn, zeta, _, _ = modes(M, C, K, W)
    np.testing.assert_allclose(resp.estimate.natural_frequency, fn, rtol=1e-4)
    np.testing.assert_allclose(resp.estimate.damping_ratio, zeta, rtol=1e-3)
    assert math.isfinite(resp.estimate.fit_quality) and resp.estimate.fit_quality > 99.0


def test_identifier_window_1e308_is_refused_and_the_node_keeps_serving(executor, ros_context):
    """Before: OverflowError killed the node. Now: success=false naming the window and
    its range; the next request fits."""
    p = _Identifier(executor, ros_context)
    y, angle, force, *_ = _stream()
    p.send(y, angle, force)
    for bad in (1e308, math.inf, math.nan, -1.0):
        resp = p.run(window=bad)
        assert not resp.success and "window must lie in [0, 2" in resp.message, resp.message
    _assert_model_modes(p.run(window=0.11))


def test_identifier_rejects_a_step_of_2_64_minus_1(executor, ros_context):
    """Before: one sample with step 2^64-1 killed the node at the next request (and the
    buffer prune keyed on it would have dropped every real sample). Now it is rejected,
    counted, and the buffered stream is untouched."""
    p = _Identifier(executor, ros_context)
    y, angle, force, n_ref, _ = _stream()
    p.send(y[:n_ref], angle[:n_ref], force[:n_ref])
    for msg_pub, msg in ((p.pub_d, DiscDisplacement(step=2 ** 64 - 1, x=0.0, y=0.0)),
                         (p.pub_s, RotorSpeed(step=2 ** 64 - 1, omega=W, angle=0.0)),
                         (p.pub_f, ImpactForce(step=2 ** 64 - 1, fx=50.0, fy=0.0))):
        p.publish(msg_pub, msg)
    p.sync()
    assert p.node.rejected == 3
    assert p.node.rejected_by["step"] == 3 and len(p.node.disp) == n_ref
    p.send(y[n_ref:], angle[n_ref:], force[n_ref:], k0=n_ref)
    resp = p.run(window=0.11)
    _assert_model_modes(resp)
    assert "rejected 3 (3 step)" in resp.message


def test_identifier_non_physical_displacement_is_rejected_not_fitted(executor, ros_context):
    """Before: one 1e308 m sample in the window gave success with 4.15 Hz, zeta 0.69,
    fit "nan %". Now the sample is rejected at the boundary (counted), the window is cut
    at it (100 samples = 20 ms, 2.5 periods) and the fit is the model's."""
    p = _Identifier(executor, ros_context)
    y, angle, force, n_ref, _ = _stream()
    y[n_ref + 100, 0] = 1e308
    p.send(y, angle, force)
    assert p.node.rejected == 1 and p.node.rejected_by["non-physical"] == 1
    resp = p.run(window=0.11)
    _assert_model_modes(resp)
    assert "vertical impact window cut" in resp.message and "1 of 1350 buffered steps missing" in resp.message


def test_identifier_fits_on_the_complete_windows_when_samples_are_lost(executor, ros_context):
    """Samples that never arrive (here: never sent, as the transport would lose them):
    a hole in the reference and one in the horizontal window. The node fits on the
    complete parts and reports the missing steps."""
    p = _Identifier(executor, ros_context)
    y, angle, force, n_ref, n_win = _stream(n_ref=300)
    lost = list(range(20, 40)) + list(range(n_ref + n_win + 300, n_ref + n_win + 310))
    p.send(y, angle, force, skip=lost)
    resp = p.run(window=0.11)
    _assert_model_modes(resp)
    assert f"30 of {y.shape[0]} buffered steps missing" in resp.message
    assert "reference steps 40-294" in resp.message and "horizontal impact window cut" in resp.message


def test_identifier_detects_a_restarted_stream(executor, ros_context):
    """A stream far ahead of the buffered one (a new plant after a long run): it is
    refused sample by sample until 100 contiguous samples show a new timeline; then
    the old buffers are dropped (counted) and the new stream is identified."""
    p = _Identifier(executor, ros_context)
    y, angle, force, *_ = _stream()
    p.send(y[:200], angle[:200], force[:200], k0=10 ** 6)
    p.send(y, angle, force)                               # from step 0 again
    assert p.node.restarts == 1 and min(p.node.disp) == 0 and p.node.rejected == 0
    _assert_model_modes(p.run(window=0.11))


def test_identifier_counts_a_lost_force_message_and_does_not_fit_across_it(executor, ros_context):
    """A lost impact_force message cannot be placed (the force is sparse): the node
    sees the gap in the publisher's sequence numbers, counts it, and treats the steps
    between the force samples around it as of unknown force. Here the first sample of
    the horizontal pulse is lost: both windows touch the unknown stretch, so the answer
    is "hit again", not a fit on a wrong force. The DDS sequence numbers are handed to
    the node's own bookkeeping (a middleware that drops a message cannot be staged)."""
    p = _Identifier(executor, ros_context)
    y, angle, force, n_ref, n_win = _stream()
    node = p.node
    seq = 0
    for j in range(y.shape[0]):
        if np.any(force[j]):
            seq += 1
            if j != n_ref + n_win:                        # the lost one
                # what _drain does with each message it takes
                node.received["impact_force"] += 1
                node._sequence("impact_force", {"publication_sequence_number": seq}, j)
                node._on_force(ImpactForce(step=j, fx=float(force[j, 0]), fy=float(force[j, 1])))
        node._on_speed(RotorSpeed(step=j, omega=W, angle=float(angle[j])))
        node._on_disp(DiscDisplacement(step=j, x=float(y[j, 0]), y=float(y[j, 1])))
    assert node.lost["impact_force"] == 1
    assert node.force_unknown == [(n_ref + 4, n_ref + n_win + 1)]
    resp = p.run(window=0.11)
    assert not resp.success and "missing samples right after the impact" in resp.message, resp.message
    assert "lost 1 impact_force" in resp.message


def test_identifier_stalled_behind_its_queue_counts_every_lost_sample(executor, ros_context):
    """The identifier does not spin while 12,000 displacement samples are published
    (a fit, a stopped process): its queue holds at most 10,000 (the Fast DDS reader
    limit of agb_common/config/fastdds_profiles.xml, = the writers' depth), and every
    message that never arrives is counted from the publisher's sequence numbers, so
    received + lost = published exactly (however many the middleware kept). (Messages
    before the first one received from a publisher are not counted: a late joiner
    looks the same; a loss shows when the next message arrives.)"""
    p = _Identifier(executor, ros_context)
    for k in range(100):                                  # the stream is established
        p.publish(p.pub_d, DiscDisplacement(step=k, x=0.0, y=0.0))
    p.sync()
    for k in range(100, 12_100):                          # not spinning
        p.pub_d.publish(DiscDisplacement(step=k, x=0.0, y=0.0))
    executor.spin_until(lambda: False, 1.0)
    n = 12_200
    for k in range(12_100, n):                            # the stream goes on
        p.pub_d.publish(DiscDisplacement(step=k, x=0.0, y=0.0))
    assert executor.spin_until(lambda: n - 1 in p.node.disp, 10.0)
    got, lost = p.node.received["displacement"], p.node.lost["displacement"]
    # the reader keeps 10,000 (max_samples, fastdds_profiles.xml) plus the probe writer's 100
    assert got + lost == n and got <= 10_000 + 200 and lost > 0


@pytest.mark.parametrize("mode", ["pid", "lqr"])
def test_controller_measurement_1e308_does_not_latch_nan(executor, ros_context, mode):
    """Before: one 1e308 m measurement made the PID and the LQR output NaN for every
    later step (until set_mode), nothing logged. Now the core rejects it (beyond the
    1 mm measurement range), the node counts it in the status and logs the reason, and
    every command before and after is finite."""
    from loop_peers import FakePeer, new_id, wait_paired
    from rclpy.parameter import Parameter

    from agb_controller.controller_node import ControllerNode
    from agb_msgs.msg import ControllerStatus, ValveCommand
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter("status_every", value=1), Parameter("mode", value=mode)])
    plant = FakePeer(ros_context, "plant", upstream_role="controller", session=new_id())
    cmds = plant.sub(ValveCommand, "valve_command")
    status = plant.sub(ControllerStatus, "controller_status")
    pub = plant.pub(DiscDisplacement, "displacement")
    executor.add_node(ctrl)
    executor.add_node(plant.node)
    assert wait_paired(executor, (ctrl.link, plant.link))
    assert executor.spin_until(lambda: ctrl.link.state == "ready" and pub.get_subscription_count() > 0, 10.0)
    xs = [1e-6] * 5 + [1e308] + [1e-6] * 20
    for k, x in enumerate(xs):
        pub.publish(DiscDisplacement(step=k, x=x, y=0.0, tag=plant.tag))
    assert executor.spin_until(lambda: len(cmds) == len(xs) and status and status[-1].step == len(xs) - 1, 10.0)
    assert [c.step for c in cmds] == list(range(len(xs)))
    u = np.array([[c.ux, c.uy] for c in cmds])
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 5.0)
    assert status[-1].rejected_measurements == 1 and ctrl.ctrl.rejected == 1


def test_identifier_node_bad_identification_value_is_one_line_exit_2(tmp_path):
    """Before: `record.sample_time=-2e-4` was accepted. Now the node process started on
    its own (the console script `ros2 run` finds) exits with status 2 and one line
    naming the file and the key."""
    import os
    import shutil
    import subprocess
    import sys

    exe = shutil.which("agb-identifier-node", path=os.path.dirname(sys.executable))
    assert exe
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path))
    p = subprocess.run([exe, "--ros-args", "-p", "overrides:=['record.sample_time=-2e-4']"],
                       capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "identification.yaml: record.sample_time: must be > 0" in lines[0]


def test_identifier_follows_one_run_and_refuses_a_second_plants_samples(executor, ros_context):
    """Two plants in one namespace: samples of another run (another ``tag.session``)
    on the same topics and steps would be mixed into the record. They are refused and
    counted ("foreign"); when the followed run stops and the other one goes on (100
    contiguous samples), the node follows the new run (a restart, logged and counted)."""
    from agb_msgs.msg import LoopTag
    p = _Identifier(executor, ros_context)
    a, b = LoopTag(session=0xA1, sender=1), LoopTag(session=0xB2, sender=2)
    y, angle, force, n_ref, _ = _stream()
    p.send(y[:100], angle[:100], force[:100], tag=a)
    junk = np.full_like(y[:50], 5e-4)                      # the other plant's disc, 0.5 mm off
    p.send(junk, angle[:50], np.zeros((50, 2)), k0=0, tag=b)
    p.send(y[100:], angle[100:], force[100:], k0=100, tag=a)
    assert p.node.rejected_by["foreign"] == 100 and p.node.session == 0xA1
    _assert_model_modes(p.run(window=0.11))
    p.send(y, angle, force, tag=b)                          # run B from step 0
    assert p.node.restarts == 1 and p.node.session == 0xB2
    assert p.node.rejected == 100                           # B's 200 undecided samples taken back
    resp = p.run(window=0.11)
    _assert_model_modes(resp)
    assert "1 stream restart(s)" in resp.message and "100 foreign" in resp.message

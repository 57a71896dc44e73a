"""identifier_node over ROS 2: records displacement, speed and hammer force
topics, answers ``run_identification`` with a ModalEstimate and publishes it;
missing records give ``success=False`` with a clear message and nothing is lost."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from agb_identification.experiment import half_sine
from agb_identification.grey_box import modes, simulate
from agb_msgs.msg import DiscDisplacement, ImpactForce, ModalEstimate, RotorSpeed
from agb_msgs.srv import RunIdentification, TriggerImpact

pytestmark = pytest.mark.ros

DT = 2e-4
M = np.array([[7.0, 0.3], [0.3, 6.5]])
C = np.array([[700.0, 60.0], [-40.0, 650.0]])
K = np.array([[4.0e6, 1.5e5], [-1.0e5, 4.4e6]])


def _stream(w, n_ref=150, n_win=600):
    """Reference, vertical impact, horizontal impact of the known 2-DOF model at speed
    w, with a 1X run-out on the encoder angle."""
    n = n_ref + 2 * n_win
    pulse = half_sine(50.0, 1e-3, DT)
    force = np.zeros((n, 2))
    force[n_ref:n_ref + pulse.size, 0] = pulse
    force[n_ref + n_win:n_ref + n_win + pulse.size, 1] = pulse
    angle = (1.0 + w * DT * np.arange(n)) % (2 * math.pi)
    y = simulate(M, C, K, force, DT) + 2e-6 * np.column_stack([np.cos(angle + 0.5), np.sin(angle + 0.5)])
    return y, angle, force, n_ref + n_win


class _Probe:
    def __init__(self, executor, ctx, node):
        self.ex, self.node = executor, node
        self.probe = Node("probe", context=ctx)
        self.pub_d = self.probe.create_publisher(DiscDisplacement, "displacement", 100)
        self.pub_s = self.probe.create_publisher(RotorSpeed, "speed", 100)
        self.pub_f = self.probe.create_publisher(ImpactForce, "impact_force", 100)
        self.est = []
        self.probe.create_subscription(ModalEstimate, "modal_estimate", self.est.append, 10)
        self.cli = self.probe.create_client(RunIdentification, "run_identification")
        executor.add_node(node)
        executor.add_node(self.probe)
        assert executor.spin_until(lambda: self.pub_d.get_subscription_count() > 0
                                   and self.pub_f.get_subscription_count() > 0
                                   and self.cli.service_is_ready())

    def send(self, y, angle, force, w, k0=0, chunk=50):
        """Publish samples k0.. in chunks, spinning until the node has each chunk
        (the loop QoS keeps the last 100 samples)."""
        for a in range(0, y.shape[0], chunk):
            for j in range(a, min(a + chunk, y.shape[0])):
                k = k0 + j
                if np.any(force[j]):
                    self.pub_f.publish(ImpactForce(step=k, fx=float(force[j, 0]), fy=float(force[j, 1])))
                self.pub_s.publish(RotorSpeed(step=k, omega=w, angle=float(angle[j])))
                self.pub_d.publish(DiscDisplacement(step=k, x=float(y[j, 0]), y=float(y[j, 1])))
            last = k0 + min(a + chunk, y.shape[0]) - 1
            assert self.ex.spin_until(lambda: last in self.node.disp and last in self.node.speed)

    def run(self, window=0.0):
        fut = self.cli.call_async(RunIdentification.Request(window=window))
        assert self.ex.spin_until(fut.done, 10.0)
        return fut.result()


def test_identifier_answers_with_the_model_modes(executor, ros_context):
    from agb_identification.identifier_node import IdentifierNode
    node = IdentifierNode(context=ros_context, parameter_overrides=[Parameter("allowed_callers", value=["*"])])
    p = _Probe(executor, ros_context, node)
    w = 3000 * math.pi / 30
    y, angle, force, _ = _stream(w)
    p.send(y, angle, force, w)
    resp = p.run(window=0.11)
    assert resp.success, resp.message
    _, fn, zeta, _, labels = modes(M, C, K, w)
    e = resp.estimate
    # exact model class, noise-free, run-out removed to the interpolation error
    # (~1e-9 m on 5 um, test_identification): fn to 1e-4, zeta to 1e-3
    np.testing.assert_allclose(e.natural_frequency, fn, rtol=1e-4)
    np.testing.assert_allclose(e.damping_ratio, zeta, rtol=1e-3)
    assert list(e.whirl) == labels == ["backward", "forward"]
    assert e.converged and e.fit_quality > 99.9 and e.omega == pytest.approx(w)
    assert executor.spin_until(lambda: len(p.est) == 1)           # also published
    assert list(p.est[0].natural_frequency) == list(e.natural_frequency)


def test_missing_records_give_a_clear_error_and_nothing_is_lost(executor, ros_context):
    from agb_identification.identifier_node import IdentifierNode
    node = IdentifierNode(context=ros_context, parameter_overrides=[Parameter("allowed_callers", value=["*"])])
    p = _Probe(executor, ros_context, node)
    resp = p.run()
    assert not resp.success and "no displacement" in resp.message
    assert len(resp.estimate.natural_frequency) == 0
    y, angle, force, k_h = _stream(0.0)
    p.send(y[:k_h], angle[:k_h], force[:k_h], 0.0)              # reference + vertical impact only
    resp = p.run()
    assert not resp.success and "no horizontal impact" in resp.message, resp.message
    assert len(node.disp) == k_h                                  # the records are kept
    bad = p.run(window=-1.0)
    assert not bad.success and "window" in bad.message
    p.send(y[k_h:], angle[k_h:], force[k_h:], 0.0, k0=k_h)        # now the horizontal one
    resp = p.run(window=0.11)
    assert resp.success, resp.message
    _, fn, _, _, _ = modes(M, C, K)
    np.testing.assert_allclose(resp.estimate.natural_frequency, fn, rtol=1e-4)
    assert list(resp.estimate.whirl) == ["", ""]                   # standstill: no whirl direction
    assert not p.est or len(p.est) == 1


def test_with_plant_node_and_trigger_impact(executor, ros_context):
    """End to end: plant_node (equivalent 2-DOF, free-running) hit through its
    trigger_impact service; its impact_force messages and displacements are all the
    identifier needs. The 2-DOF plant is inside the model class and noise-free: fn
    to 1e-4 of the plant's own eigenvalues."""
    from agb_common.params import load
    from agb_identification.identifier_node import IdentifierNode
    from agb_plant_sim.plant import equivalent_2dof
    from agb_plant_sim.plant_node import PlantNode
    ov = ["model=equivalent_2dof", "equivalent_2dof.damping_ratio_x=0.05",
          "equivalent_2dof.damping_ratio_y=0.05"]
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("overrides", value=ov), Parameter("lockstep", value=False),
        Parameter("steps_per_tick", value=10), Parameter("tick", value=0.002),
        Parameter("allowed_callers", value=["*"])])  # the probe calls trigger_impact (unauthenticated: anyone)
    ident = IdentifierNode(context=ros_context, parameter_overrides=[Parameter("allowed_callers", value=["*"])])
    probe = Node("probe", context=ros_context)
    hit = probe.create_client(TriggerImpact, "trigger_impact")
    run = probe.create_client(RunIdentification, "run_identification")
    for n in (plant, ident, probe):
        executor.add_node(n)
    assert executor.spin_until(lambda: hit.service_is_ready() and run.service_is_ready())

    def wait_steps(n):
        k = plant.sim.k + n
        assert executor.spin_until(lambda: plant.sim.k >= k, 20.0)

    def trigger(fx, fy):
        fut = hit.call_async(TriggerImpact.Request(fx=fx, fy=fy, duration=1e-3))
        assert executor.spin_until(fut.done) and fut.result().accepted

    wait_steps(150)                                    # reference 30 ms at standstill
    trigger(50.0, 0.0)
    wait_steps(700)
    trigger(0.0, 50.0)
    wait_steps(700)
    k = plant.sim.k                                     # let the identifier catch up
    assert executor.spin_until(lambda: ident.disp and max(ident.disp) >= k, 20.0)
    fut = run.call_async(RunIdentification.Request(window=0.12))
    assert executor.spin_until(fut.done, 10.0)
    resp = fut.result()
    assert resp.success, resp.message
    assert len(ident.force) == 2 * 5                   # two 5-sample half-sines recorded
    A, _, _, _ = equivalent_2dof(load("plant", ov))
    lam = np.linalg.eigvals(A)
    fn = np.sort(lam.imag[lam.imag > 0]) / (2 * math.pi)
    np.testing.assert_allclose(resp.estimate.natural_frequency, fn, rtol=1e-4)
    np.testing.assert_allclose(resp.estimate.damping_ratio, [0.05, 0.05], rtol=1e-3)

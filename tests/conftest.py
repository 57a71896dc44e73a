"""Shared pytest fixtures: pinned threads, an rclpy context and executor.

Tests are launch-free: nodes are constructed in-process and spun with a real
rclpy executor (``spin_until``), so a test sees exactly the messages a node
publishes over the middleware.
"""
from __future__ import annotations

import os
import tempfile
import time

# Solver timings and even results of threaded BLAS vary on 2-core machines.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("HOME", tempfile.gettempdir())      # rclpy needs a log dir
os.environ.setdefault("ROS_LOG_DIR", os.path.join(tempfile.gettempdir(), "agb_ros_logs"))
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

try:                       # the nodes' Fast DDS profile, before any test creates a participant
    from agb_common import dds_profile
    dds_profile.ensure()
except ImportError:  # pragma: no cover - not set up
    pass

_DOMAIN = str(100 + os.getpid() % 100)  # keep parallel runs apart


@pytest.fixture
def ros_context():
    """An initialised rclpy context of its own, shut down afterwards."""
    rclpy = pytest.importorskip("rclpy")
    os.environ.setdefault("ROS_DOMAIN_ID", _DOMAIN)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


@pytest.fixture
def executor(ros_context):
    """A SingleThreadedExecutor on ``ros_context``; nodes added to it are
    destroyed at teardown. Use ``executor.spin_until(pred, timeout)``."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)

    def spin_until(predicate, timeout: float = 5.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            ex.spin_once(timeout_sec=0.01)
        return bool(predicate())

    ex.spin_until = spin_until
    try:
        yield ex
    finally:
        for node in list(ex.get_nodes()):
            ex.remove_node(node)
            node.destroy_node()
        ex.shutdown()


def pytest_collection_modifyitems(config, items):
    """Every test that gets an rclpy context (the ``ros_context`` / ``executor``
    fixtures, directly or through another fixture) carries the ``ros`` marker,
    so ``-m "not ros"`` deselects every test that spins nodes; files whose tests
    all spin nodes say so with ``pytestmark = pytest.mark.ros`` as well."""
    ros = pytest.mark.ros
    for item in items:
        if "ros_context" in getattr(item, "fixturenames", ()) and item.get_closest_marker("ros") is None:
            item.add_marker(ros)

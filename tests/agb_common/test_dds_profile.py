"""The agb Fast DDS profile (agb_common/config/fastdds_profiles.xml) sends Fast DDS'
own errors to stderr, so the stdout of a ROS process (`agb ... --json`) stays its own."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

PROBE = ("from agb_common import dds_profile; dds_profile.ensure(); import rclpy; rclpy.init(); "
         "n = rclpy.create_node('dds_log_probe'); print('ok'); n.destroy_node(); rclpy.shutdown()")


def test_fast_dds_errors_go_to_stderr_not_stdout():
    env = {k: v for k, v in os.environ.items() if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE",
                                                            "FASTDDS_DEFAULT_PROFILES_FILE")}
    env["ROS_DISCOVERY_SERVER"] = "300.1.1.1:11811"          # not an address: Fast DDS logs an error
    p = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout == "ok\n"                                  # nothing of Fast DDS' in it
    assert "SERVER_CLIENT_DISCOVERY" in p.stderr and "300.1.1.1" in p.stderr

"""The Fast DDS profile of the agb nodes (no rclpy import: usable before rclpy is).

:func:`ensure` points ``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS 2.x, Jazzy)
and ``FASTDDS_DEFAULT_PROFILES_FILE`` (3.x) at ``config/fastdds_profiles.xml``
unless already set: reader and writer resource limits of 10,000 samples
instead of Fast DDS' 5,000, so a 10,000-sample burst is held (the file says
why). It must run before the process creates its first DDS participant
(``rclpy.init``); :mod:`agb_common.qos` and :mod:`agb_common.ros_common` call it on import, which
every agb node does first.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PROFILE", "ensure"]

PROFILE = Path(__file__).resolve().parent / "config" / "fastdds_profiles.xml"


def ensure() -> str:
    """Set the profile variables if unset; returns the file in force."""
    for var in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
        os.environ.setdefault(var, str(PROFILE))
    return os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]

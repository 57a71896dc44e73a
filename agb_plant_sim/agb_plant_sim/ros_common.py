"""Moved to :mod:`agb_common.ros_common` (node helpers) and :mod:`agb_common.qos`
(QoS profiles) in issue 13; this re-export keeps the old imports working."""
from __future__ import annotations

from typing import Any

from agb_common import ros_common as _impl
from agb_common.qos import (COMMAND_PUB, COMMAND_SUB, EVENT_PUB, EVENT_SUB, STATE_PUB, STATE_SUB, STREAM_DEPTH,
                            STREAM_PUB, STREAM_SUB)
from agb_common.ros_common import Spec, declare_params, load_node_params, make_executor, message_type, run_node, stamp

__all__ = ["run_node", "make_executor", "stamp", "message_type", "load_node_params", "Spec", "declare_params",
           "STREAM_DEPTH", "STREAM_PUB", "STREAM_SUB", "COMMAND_PUB", "COMMAND_SUB",
           "STATE_PUB", "STATE_SUB", "EVENT_PUB", "EVENT_SUB"]


def __getattr__(name: str) -> Any:
    return getattr(_impl, name)

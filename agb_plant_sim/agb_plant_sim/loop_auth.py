"""Moved to :mod:`agb_common.loop_auth` (issue 13); this re-export keeps the old path working."""
from __future__ import annotations

from typing import Any

from agb_common import loop_auth as _impl
from agb_common.loop_auth import *  # noqa: F403

__all__ = list(_impl.__all__)


def __getattr__(name: str) -> Any:
    return getattr(_impl, name)

"""Moved to :mod:`agb_common.discretize` (issue 13); this re-export keeps the old path working."""
from agb_common.discretize import polynomial_hold, zoh

__all__ = ["zoh", "polynomial_hold"]

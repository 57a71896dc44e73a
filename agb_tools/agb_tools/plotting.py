"""The one place agb selects matplotlib's backend: Agg (PNG files, no display).

Import pyplot through :func:`pyplot` (imported on first use, which keeps the
start-up of ``agb`` fast); figure helpers live in :mod:`agb_tools.figures`.
"""
from __future__ import annotations

from types import ModuleType

__all__ = ["pyplot"]


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` with the Agg backend selected.

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt

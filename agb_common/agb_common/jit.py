"""Optional numba compilation of the hot-path kernels; the numpy path is the fallback.

A core keeps its numpy implementation and asks :func:`compiled` for a compiled
kernel: it gets ``numba.njit(cache=True)`` of the function when numba is importable
(the ``fast`` extra of pyproject.toml, installed by ``scripts/setup.sh``) and not
disabled, else ``None`` and stays on numpy. Selection: ``AGB_NUMBA=0`` (also
``off``/``false``/``no``) forces numpy everywhere; a core's ``required`` argument
overrides per object (True: numba or an error, False: numpy).

Cache: numba's on-disk cache, in ``$NUMBA_CACHE_DIR``; when that is unset it is set,
before numba is imported, to ``numba/`` in the agb cache folder (``$AGB_CACHE_DIR``,
else ``~/.cache/agb``, as the bearing tables), never beside the installed sources, so
a read-only install still caches (``scripts/quickstart.sh`` and ``test.sh`` point it at
the checkout's ``.build/numba``). If the folder cannot be written the kernels are
compiled in each process instead (about a second each).
"""
from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["available", "compiled", "cache_dir", "enabled"]

_KERNELS: dict[str, Callable[..., Any]] = {}
_STATE: dict[str, Any] = {}


def enabled() -> bool:
    """False when ``AGB_NUMBA`` disables the compiled kernels."""
    return os.environ.get("AGB_NUMBA", "").strip().lower() not in ("0", "off", "false", "no")


def cache_dir() -> Path:
    """Folder of numba's kernel cache (``$NUMBA_CACHE_DIR``, else ``<agb cache>/numba``)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("AGB_CACHE_DIR")
    return (Path(base) if base else Path.home() / ".cache" / "agb") / "numba"


def _numba() -> Any:
    """The numba module (imported once, cache folder set first), or None."""
    if "numba" not in _STATE:
        d = cache_dir()
        os.environ.setdefault("NUMBA_CACHE_DIR", str(d))
        try:
            d.mkdir(parents=True, exist_ok=True)
            _STATE["cache"] = os.access(d, os.W_OK)
        except OSError:
            _STATE["cache"] = False
        mod: Any = None
        try:
            import numba
            mod = numba
        except ImportError:
            pass
        _STATE["numba"] = mod
    return _STATE["numba"]


def available() -> bool:
    """True when numba can be imported (whether or not ``AGB_NUMBA`` disables it)."""
    return _numba() is not None


def compiled(fn: Callable[..., Any], name: str, required: bool | None = None,
             reassociate: bool = False) -> Callable[..., Any] | None:
    """``fn`` compiled by numba (memoised by ``name``), or None for the numpy path.

    ``reassociate``: let LLVM reorder sums (and fuse multiply-adds) so reductions
    vectorise; results then differ from the numpy path by round-off (no other
    fast-math flag: NaN and infinity keep their IEEE meaning).

    ``required``: None selects automatically (numba if importable and ``enabled()``),
    True demands numba (ImportError without it), False returns None.
    """
    if required is False or (required is None and not enabled()):
        return None
    nb = _numba()
    if nb is None:
        if required:
            raise ImportError("numba is not installed: pip install 'agb[fast]' (or use the numpy path)")
        return None
    if name not in _KERNELS:
        flags = {"reassoc", "contract"} if reassociate else False
        _KERNELS[name] = nb.njit(cache=bool(_STATE["cache"]), nogil=True, fastmath=flags)(fn)
    return _KERNELS[name]

"""Typed result objects: frozen dataclasses that still read like the dicts they replace.

A result class derives from :class:`ResultMapping` and is a ``@dataclass(frozen=True)``:
its fields are typed attributes (``res.amp_x``), and for code written against
the old dicts it is also a read-only mapping over its fields (``res["amp_x"]``,
``dict(res)``). :meth:`ResultMapping.to_dict` gives plain values for ``--json``
(arrays as lists, complex numbers as ``{"re", "im"}``, non-finite floats as None).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

__all__ = ["ResultMapping", "plain"]


def plain(obj: Any) -> Any:
    """JSON-ready copy of a value: arrays to lists, numpy scalars to Python ones.

    Parameters
    ----------
    obj : object
        A value of a result (nested dicts, lists, arrays, numbers, results).

    Returns
    -------
    object
        Built of dict, list, str, int, float (finite), bool and None only.
    """
    if isinstance(obj, ResultMapping):
        return obj.to_dict()
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return {"re": plain(float(obj.real)), "im": plain(float(obj.imag))}
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


class ResultMapping(Mapping[str, Any]):
    """Base of the frozen result dataclasses: a read-only mapping over the fields."""

    def _names(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self)]  # type: ignore[arg-type]

    def __getitem__(self, key: str) -> Any:
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain, JSON-ready values.

        Returns
        -------
        dict
            Field name to :func:`plain` value.
        """
        return {k: plain(getattr(self, k)) for k in self._names()}

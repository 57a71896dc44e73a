"""Units and valid ranges of parameter-file values, read from their comments.

Every value in an agb parameter file carries its provenance in a comment;
the comment also starts with the value's unit in brackets and, where the
physics bounds the value, its range in braces with the reason::

    travel: 45.0e-6   # [m] {(0, inf): a length} extension at u_max: Table 2.2 ...
    bias: 5.0         # [V] {[0, 10]: the amplifier input range 0-10 V (thesis)} operating voltage ...
    # [s] {(0, inf): a duration} fitted length after each impact: ...
    window: 0.2

The tag is the start of the value's inline comment or, without one, the
last line starting with ``[`` of the comment block right above the key at
the key's indentation (the style of a long explanation). ``[-]`` is a pure
number (counts, ratios, factors). The range is an interval ``[lo, hi]``,
``(lo, hi]``, ``[lo, inf)``, ... (``inf`` / ``-inf`` for a side without a
bound), inclusive at ``[`` / ``]``, then ``:`` and the reason (its
provenance: the physics, a thesis value, or why it was chosen). Strings and
booleans have no unit (``-``) unless tagged. :func:`file_meta` reads a file's
tags (pure, no rclpy); ``ros_common.load_node_params`` puts them into each
parameter's ``ParameterDescriptor`` (description, floating-point/integer
range). A malformed tag is a :class:`ParamError` naming file, key and line.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

from agb_common.params import ParamError, _Loader

__all__ = ["Meta", "file_meta", "parse_tag", "parse_range"]

_TAG = re.compile(r"^\[(?P<unit>[^\[\]]+)\]\s*(?:\{(?P<range>[^{}]*)\})?\s*(?P<text>.*)$")
_RANGE = re.compile(r"^(?P<open>[\[(])\s*(?P<lo>[^,\s]+)\s*,\s*(?P<hi>[^\])\s]+)\s*(?P<close>[\])])\s*:\s*(?P<why>\S.*)$")


def interval_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    """A range as written, e.g. ``(0, 60]`` (a missing bound is an open infinity); '' without bounds."""
    if lo is None and hi is None:
        return ""
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{'(' if lo_open or lo is None else '['}{a}, {b}{')' if hi_open or hi is None else ']'}"


@dataclass(frozen=True)
class Meta:
    """Unit, range and provenance text of one value (``lo``/``hi`` None: no bound)."""
    unit: str
    text: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    why: str = ""                      # provenance of the range

    @property
    def interval(self) -> str:
        """The range as written, e.g. ``(0, inf)``; '' without one."""
        return interval_text(self.lo, self.hi, self.lo_open, self.hi_open)


def _bound(text: str, where: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"range bound {text!r} of {where} is not a number") from None
    if math.isnan(v):
        raise ValueError(f"range bound of {where} is NaN")
    return None if math.isinf(v) else v


def parse_range(text: str, where: str = "the range") -> tuple[float | None, float | None, bool, bool, str]:
    """``"(0, 1]: a fraction"`` -> (lo, hi, lo_open, hi_open, why); ValueError if malformed."""
    m = _RANGE.match(text.strip())
    if not m:
        raise ValueError(f"range {{{text}}} of {where}: expected {{[lo, hi]: reason}} (brackets or parentheses, "
                         "inf for no bound, then ':' and the reason)")
    lo, hi = _bound(m["lo"], where), _bound(m["hi"], where)
    if lo is not None and hi is not None and lo > hi:
        raise ValueError(f"range {{{text}}} of {where}: lower bound above the upper one")
    return lo, hi, m["open"] == "(", m["close"] == ")", m["why"].strip()


def parse_tag(comment: str, where: str = "the value") -> Meta | None:
    """The :class:`Meta` of a comment's text (without ``#``), None if it has no ``[unit]`` tag."""
    m = _TAG.match(comment.strip())
    if not m:
        return None
    unit = m["unit"].strip()
    if m["range"] is None:
        return Meta(unit=unit, text=m["text"].strip())
    lo, hi, lo_open, hi_open, why = parse_range(m["range"], where)
    return Meta(unit=unit, text=m["text"].strip(), lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, why=why)


def _comment_of(line: str, start: int) -> str | None:
    """Text of the ``#`` comment of ``line`` at or after column ``start`` (None if none).
    The values of parameter files hold no ``#`` (numbers, names, flow lists)."""
    i = line.find("#", start)
    if i < 0 or (i > 0 and not line[i - 1].isspace()):
        return None
    return line[i + 1:]


def _leaves(node: yaml.Node, prefix: str, out: dict[str, tuple[yaml.Node, yaml.Node]]) -> None:
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            path = f"{prefix}{k.value}"
            if isinstance(v, yaml.MappingNode):
                _leaves(v, path + ".", out)
            else:
                out[path] = (k, v)


@lru_cache(maxsize=32)
def _file_meta(path: str, stamp: tuple[int, int]) -> dict[str, Meta]:
    text = Path(path).read_text()
    lines = text.splitlines()
    try:
        root = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise ParamError(path, None, f"malformed YAML: {exc}") from None
    leaves: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    if root is not None:
        _leaves(root, "", leaves)
    out: dict[str, Meta] = {}
    for key, (knode, vnode) in leaves.items():
        where = f"{key} (line {knode.start_mark.line + 1})"
        comment = None
        if vnode.start_mark.line == knode.start_mark.line:        # inline, after a one-line value
            comment = _comment_of(lines[vnode.end_mark.line], vnode.end_mark.column)
        if comment is None or not comment.strip().startswith("["):
            col, i, block = knode.start_mark.column, knode.start_mark.line - 1, []
            while i >= 0 and lines[i][:col].strip() == "" and lines[i][col:col + 1] == "#":
                block.append(lines[i][col + 1:])
                i -= 1
            tagged = [c for c in block if c.strip().startswith("[")]     # block is bottom-up
            comment = tagged[0] if tagged else comment
        if comment is None:
            continue
        try:
            meta = parse_tag(comment, where)
        except ValueError as exc:
            raise ParamError(path, key, str(exc)) from None
        if meta is not None:
            out[key] = meta
    return out


def file_meta(path: str | Path) -> dict[str, Meta]:
    """``{dotted path: Meta}`` of the tagged values of the parameter file ``path``
    (untagged values are absent). Cached per file, modification time and size."""
    p = Path(path)
    st = p.stat()
    return dict(_file_meta(str(p), (st.st_mtime_ns, st.st_size)))

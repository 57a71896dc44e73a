"""Raw CDR of the agb loop messages, packed and read with ``struct`` (no rclpy).

The 5 kHz loop publishes and takes its per-step messages as serialised bytes
(``Publisher.publish(bytes)``, ``create_subscription(..., raw=True)``): rclpy's
conversion between Python message objects and CDR costs several times the
rest of a hop (issue 10: a 3-hop ping-pong of the agb types with message
objects about 115 us a trip, with bytes about 22 us, same executor). This
module writes and reads those bytes directly.

Encoding: what Fast DDS (rmw_fastrtps_cpp, the Jazzy wheels' RMW) sends for
these types, plain CDR (XCDR1) little-endian: the 4-byte encapsulation header
``00 01 00 00``, then the fields, each aligned to its own size counted from
the end of that header. Every loop type starts with ``std_msgs/Header`` (int32
sec, uint32 nanosec, string frame_id: uint32 length incl. the NUL, the
characters, NUL) and ends with ``agb_msgs/LoopTag`` (uint64 sender, session,
mac); the fields between are fixed (``LAYOUTS``), so a message is one
``struct`` call for each frame_id length (compiled once, cached). Padding is
written as zeros; on reading it is skipped (Fast-CDR leaves junk there).

:func:`codec` gives the :class:`Codec` of a type. ``encode`` returns the
bytes, ``decode`` the values as one flat tuple ``(sec, nanosec, frame_id,
<fields of LAYOUTS in order, arrays flattened>, sender, session, mac)``.
Bytes in another encoding (big-endian, XCDR2) are not decoded here
(:class:`CodecError`; :func:`is_plain_le` tells first): a node decodes those
with rclpy instead. tests/test_loop_codec.py checks every type and frame_id
length against ``rclpy.serialization`` both ways.
"""
from __future__ import annotations

import operator
import struct
from collections.abc import Callable, Sequence
from typing import Any

from agb_common.loop_auth import HOT

#: bytes as rclpy hands them over (raw subscriptions) or the codec makes them
Raw = bytes | bytearray | memoryview

__all__ = ["LAYOUTS", "Codec", "CodecError", "codec", "is_plain_le", "stamp_parts", "field_types", "tag_of", "frame_end", "ENCAPSULATION",
           "TAG"]

#: the encapsulation header of plain CDR, little-endian (options 0)
ENCAPSULATION = b"\x00\x01\x00\x00"
#: the closing LoopTag: sender, session, mac
TAG = struct.Struct("<QQQ")
_U32 = struct.Struct("<I")

#: per type: struct format of the fields between the header and the tag (XCDR1
#: little-endian, 8-aligned start; ``x`` = padding), and the field names (``name*n``:
#: an array of n; ``name.sec``, ``name.nanosec``: a builtin_interfaces/Time field, int32
#: and uint32). The same layouts as agb_common's loop authentication packs
#: (loop_auth.HOT) plus SpeedCommand (no step; its start_time after the two float64s).
LAYOUTS: dict[str, tuple[str, tuple[str, ...]]] = {
    **HOT, "SpeedCommand": ("ddiI", ("omega", "acceleration", "start_time.sec", "start_time.nanosec"))}


_ROS_TYPE = {"Q": "uint64", "I": "uint32", "i": "int32", "d": "float64", "?": "bool"}
#: the nested message a pair of dotted fields (``name.sec``, ``name.nanosec``) stands for
_TIME = "builtin_interfaces/msg/Time"


def field_types(name: str) -> list[tuple[str, str, int]]:
    """``[(field, ROS base type, array length or 0), ...]`` of a layout, between the
    header and the tag: what a bag's definition of the type must say for the codec
    to read its messages (agb_tools.bag.BagReader.raw_decoder). A Time field
    (``name.sec``, ``name.nanosec``) is one entry ``(name, "builtin_interfaces/msg/Time", 0)``."""
    import re
    fmt, fields = LAYOUTS[name]
    tokens = [(_ROS_TYPE[ch], int(n or 1)) for n, ch in re.findall(r"(\d*)([A-Za-z?])", fmt) if ch != "x"]
    out: list[tuple[str, str, int]] = []
    i, left = 0, tokens[0][1]
    for f in fields:
        field, _, n = f.partition("*")
        count = int(n or 1)
        if left < count:
            raise AssertionError(f"{name}: layout and fields disagree at {f}")
        if "." in field:                      # a Time's sec (int32) then nanosec (uint32)
            outer, _, part = field.partition(".")
            want = "int32" if part == "sec" else "uint32"
            if tokens[i][0] != want or n:
                raise AssertionError(f"{name}: {field} must be one {want}")
            if part == "sec":
                out.append((outer, _TIME, 0))
        else:
            out.append((field, tokens[i][0], int(n or 0)))
        left -= count
        if left == 0 and i + 1 < len(tokens):
            i += 1
            left = tokens[i][1]
    return out


class CodecError(ValueError):
    """Bytes that are not a message of the codec's type in plain little-endian CDR."""


def stamp_parts(t: float) -> tuple[int, int]:
    """(sec, nanosec) of a time [s]: the same split as ``agb_common.ros_common.stamp``."""
    sec = int(t // 1)
    return sec, min(int(round((t - sec) * 1e9)), 999_999_999)


def is_plain_le(raw: Raw) -> bool:
    """True for plain CDR little-endian bytes (what :meth:`Codec.decode` reads)."""
    return bytes(raw[:2]) == b"\x00\x01"


def tag_of(raw: Raw) -> tuple[int, int, int]:
    """(sender, session, mac) of a serialised agb message (little-endian; the tag closes it)."""
    s, se, m = TAG.unpack_from(raw, len(raw) - 24)
    return int(s), int(se), int(m)


def frame_end(raw: Raw) -> int:
    """Offset of the first byte after the header's frame_id string (before padding)."""
    return 16 + int(_U32.unpack_from(raw, 12)[0])


class Codec:
    """Packs and reads one loop message type (see the module docstring)."""

    __slots__ = ("name", "body", "fields", "n_values", "size_body", "_enc", "_dec", "_get")

    def __init__(self, name: str):
        if name not in LAYOUTS:
            raise KeyError(f"no raw CDR layout for {name!r} (have {', '.join(LAYOUTS)})")
        self.name = name
        self.body, self.fields = LAYOUTS[name]
        self.n_values = len(struct.Struct("<" + self.body.replace("x", "")).unpack(
            bytes(struct.calcsize("<" + self.body.replace("x", "")))))
        self.size_body = struct.calcsize("<" + self.body)
        self._enc: dict[int, struct.Struct] = {}       # frame_id length -> whole-message struct
        self._dec: dict[int, struct.Struct] = {}       # string length incl. NUL -> struct
        self._get = [(operator.attrgetter(f.partition("*")[0]), f.partition("*")[0], bool(f.partition("*")[2]))
                     for f in self.fields]             # (getter, name, is an array) per field

    def _struct(self, n_chars: int) -> struct.Struct:
        """The struct of a whole message whose frame_id has ``n_chars`` characters."""
        s = self._enc.get(n_chars)
        if s is None:
            end = 16 + n_chars + 1                    # after the string and its NUL
            pad = (-(end - 4)) % 8                    # the body starts 8-aligned (from the encapsulation's end)
            s = self._enc[n_chars] = self._dec[n_chars + 1] = struct.Struct(
                f"<4siII{n_chars + 1}s{pad}x{self.body}QQQ")
        return s

    def size(self, frame_id: str | bytes = b"") -> int:
        """Bytes of a message with this frame_id."""
        return self._struct(len(frame_id.encode() if isinstance(frame_id, str) else frame_id)).size

    def body_offset(self, raw: Raw) -> int:
        """Offset of the first field after the header in ``raw``."""
        end = 16 + int(_U32.unpack_from(raw, 12)[0])
        return end + (-(end - 4)) % 8

    def encode(self, sec: int, nanosec: int, frame_id: bytes, values: Sequence[Any], sender: int, session: int,
               mac: int = 0) -> bytes:
        """The message's bytes; ``values`` the fields of LAYOUTS in order, arrays flattened
        (``frame_id`` as bytes, ASCII; ``values`` a sequence)."""
        return self._struct(len(frame_id)).pack(ENCAPSULATION, sec, nanosec, len(frame_id) + 1, frame_id,
                                                *values, sender, session, mac)

    def packer(self, frame_id: bytes) -> Callable[..., bytes]:
        """A function ``(sec, nanosec, *values, sender, session, mac) -> bytes`` for one
        frame_id (the hot path: no lookups per message)."""
        pack = self._struct(len(frame_id)).pack
        head = (ENCAPSULATION,)
        n = len(frame_id) + 1

        def packed(sec: int, nanosec: int, *rest: Any) -> bytes:
            return pack(*head, sec, nanosec, n, frame_id, *rest)
        return packed

    def decode(self, raw: Raw) -> tuple[Any, ...]:
        """``(sec, nanosec, frame_id (str), *values, sender, session, mac)`` of ``raw``;
        :class:`CodecError` if the bytes are not this type in plain little-endian CDR."""
        if raw[:2] != b"\x00\x01":
            raise CodecError(f"{self.name}: encapsulation {bytes(raw[:2]).hex()} is not plain CDR "
                             "little-endian (00 01)")
        try:
            n = _U32.unpack_from(raw, 12)[0]
            s = self._dec.get(n)
            if s is None:
                if n < 1:
                    raise CodecError(f"{self.name}: frame_id length {n} (a CDR string has its NUL)")
                s = self._struct(n - 1)
            if len(raw) != s.size:
                raise CodecError(f"{self.name}: {len(raw)} bytes, expected {s.size} for a frame_id of "
                                 f"{n - 1} characters")
            v = s.unpack(raw)
        except struct.error as exc:
            raise CodecError(f"{self.name}: {exc}") from None
        frame = v[4]
        return (v[1], v[2], frame[:frame.index(b"\0")].decode() if b"\0" in frame else frame.decode(),
                *v[5:])

    def values(self, msg: Any) -> list[Any]:
        """The fields of LAYOUTS of a message object (arrays flattened), for :meth:`encode`."""
        out: list[Any] = []
        for get, name, array in self._get:
            v = get(msg)
            if array:
                out.extend(bool(x) if name == "saturated" else float(x) for x in v)
            else:
                out.append(v)
        return out

    def from_message(self, msg: Any) -> bytes:
        """The bytes of a message object (rclpy or any object with the same fields)."""
        st, tag = msg.header.stamp, msg.tag
        return self.encode(st.sec, st.nanosec, msg.header.frame_id.encode(), self.values(msg), tag.sender,
                           tag.session, tag.mac)


_CODECS: dict[str, Codec] = {}


def codec(name: str) -> Codec:
    """The :class:`Codec` of a loop type, by its short (``ValveState``) or full
    (``agb_msgs/msg/ValveState``) name."""
    short = name.rsplit("/", 1)[-1]
    c = _CODECS.get(short)
    if c is None:
        c = _CODECS[short] = Codec(short)
    return c

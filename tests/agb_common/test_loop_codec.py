"""loop_codec: the raw CDR of the loop messages equals rclpy's serialisation.

Every loop type, every frame_id length 0..9 (the padding before the fixed
fields takes all its values), random field values (arrays, bools, extreme
integers): bytes written by the codec decode with ``rclpy.serialization`` to
the same message, and bytes written by rclpy decode with the codec to the same
values (rclpy leaves junk in padding bytes, hence values are compared, not
bytes, in that direction). Bad bytes give a CodecError naming the type."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from agb_common.loop_codec import LAYOUTS, CodecError, codec, is_plain_le, tag_of

msgs = pytest.importorskip("agb_msgs.msg")
serialization = pytest.importorskip("rclpy.serialization")

FRAMES = ["", "d", "ab", "abc", "disc", "frame", "gas_bea", "gas_bear", "gas_beari"]
_U64 = 2**64 - 1


def _values(name: str, rng: random.Random) -> list:
    fmt = LAYOUTS[name][0]
    out: list = []
    import re
    for count, ch in re.findall(r"(\d*)([A-Za-z?])", fmt):
        for _ in range(int(count or 1)):
            if ch == "Q":
                out.append(rng.choice([0, 1, _U64, rng.getrandbits(64)]))
            elif ch == "I":
                out.append(rng.choice([0, 2**32 - 1, rng.getrandbits(32)]))
            elif ch == "i":
                out.append(rng.choice([0, -2**31, 2**31 - 1, rng.randint(-2**31, 2**31 - 1)]))
            elif ch == "d":
                out.append(rng.choice([0.0, -0.0, 1e-300, -3.5e7, rng.uniform(-1, 1), math.inf]))
            elif ch == "?":
                out.append(rng.random() < 0.5)
    return out


def _message(name: str, frame: str, vals: list, tag: tuple[int, int, int], stamp: tuple[int, int]):
    m = getattr(msgs, name)()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    it = iter(vals)
    for f in LAYOUTS[name][1]:
        field, _, n = f.partition("*")
        obj, _, attr = field.rpartition(".")         # start_time.sec: a field of a nested Time
        target = getattr(m, obj) if obj else m
        if n:
            setattr(target, attr, [next(it) for _ in range(int(n))])
        else:
            setattr(target, attr, next(it))
    m.tag.sender, m.tag.session, m.tag.mac = tag
    return m


def _flat(name: str, m) -> list:
    return codec(name).values(m)


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_codec_equals_rclpy_serialisation_both_ways(name):
    rng = random.Random(hash(name) & 0xFFFF)
    cls = getattr(msgs, name)
    c = codec(name)
    for frame in FRAMES:
        for _ in range(5):
            vals = _values(name, rng)
            tag = (rng.getrandbits(64), rng.getrandbits(64), rng.choice([0, _U64, rng.getrandbits(64)]))
            stamp = (rng.randint(-2**31, 2**31 - 1), rng.randint(0, 2**32 - 1))
            raw = c.encode(*stamp, frame.encode(), vals, *tag)
            assert is_plain_le(raw) and len(raw) == c.size(frame)
            back = serialization.deserialize_message(raw, cls)          # ours -> rclpy
            assert (back.header.stamp.sec, back.header.stamp.nanosec) == stamp
            assert back.header.frame_id == frame
            assert _flat(name, back) == vals
            assert (back.tag.sender, back.tag.session, back.tag.mac) == tag
            theirs = serialization.serialize_message(_message(name, frame, vals, tag, stamp))
            assert len(theirs) == len(raw)                           # same layout, same size
            dec = c.decode(theirs)                                   # rclpy -> ours
            assert dec[:3] == (*stamp, frame)
            assert list(dec[3:-3]) == vals and dec[-3:] == tag
            assert tag_of(theirs) == tag
            assert c.body_offset(theirs) == c.body_offset(raw)
            assert c.from_message(back) == raw                       # object -> the same bytes
            assert c.packer(frame.encode())(*stamp, *vals, *tag) == raw


def test_valve_state_arrays_pack_as_numpy_bytes():
    """The valve node packs its float64 arrays with tobytes(): the same bytes as the floats."""
    c = codec("agb_msgs/msg/ValveState")
    arrays = [np.arange(4, dtype=float) * k for k in range(1, 7)]
    vals = [7] + [float(x) for a in arrays for x in a] + [True, False, True, False] + [1, 2, 3]
    raw = c.encode(1, 2, b"disc", vals, 5, 6, 7)
    off = c.body_offset(raw)
    assert raw[off + 8:off + 8 + 192] == b"".join(a.tobytes() for a in arrays)
    assert bytes(np.array([True, False, True, False])) == raw[off + 200:off + 204]


def test_layouts_are_the_loop_auth_packings():
    from agb_common.loop_auth import HOT
    for name, layout in HOT.items():
        assert LAYOUTS[name] == layout


def test_bad_bytes_are_a_clear_error():
    c = codec("DiscDisplacement")
    raw = c.encode(0, 0, b"disc", [1, 0.5, 0.25], 1, 2, 3)
    with pytest.raises(CodecError, match="DiscDisplacement: encapsulation 0000 is not plain CDR little-endian"):
        c.decode(b"\x00\x00" + raw[2:])
    with pytest.raises(CodecError, match="DiscDisplacement: 75 bytes, expected 76"):
        c.decode(raw[:-1])
    with pytest.raises(CodecError, match="DiscDisplacement"):
        c.decode(raw[:10])
    with pytest.raises(KeyError, match="no raw CDR layout for 'PlantStatus'"):
        codec("agb_msgs/msg/PlantStatus")


@pytest.mark.parametrize("name", ["DiscDisplacement", "RotorSpeed", "ValveCommand", "ImpactForce", "ValveState",
                                  "BearingState"])
def test_mac_signed_from_the_bytes_is_the_mac_of_the_message(name):
    """LoopAuth.cdr_signer (the raw loop) gives the MAC LoopAuth.sign gives the same
    message object, and both check paths (object, bytes) accept it; a changed byte fails."""
    from agb_common.loop_auth import LoopAuth, new_key
    key = new_key()
    signer, obj, chk = LoopAuth(key, memo=False), LoopAuth(key, memo=False), LoopAuth(key, memo=False)
    rng = random.Random(7)
    c = codec(name)
    for frame in ("", "disc", "gas_bearing"):
        vals = _values(name, rng)
        if name == "BearingState":
            vals = [v if v != math.inf else 1.0 for v in vals]
        raw = signer.cdr_signer("/agb/t", name)(c.encode(3, 4, frame.encode(), vals, 11, 12, 0))
        m = _message(name, frame, vals, (11, 12, 0), (3, 4))
        assert obj.sign("/agb/t", m) == tag_of(raw)[2] != 0
        back = serialization.deserialize_message(raw, getattr(msgs, name))
        assert chk.verify("/agb/t", back)
        assert chk.cdr_checker("/agb/t", name)(raw)[3] == tag_of(raw)[2]
        assert chk.cdr_checker("/agb/t", name)(serialization.serialize_message(back))
        bad = bytearray(raw)
        bad[c.body_offset(raw) + 9] ^= 1                         # one bit of the first value after step
        assert chk.cdr_checker("/agb/t", name)(bytes(bad)) is False
        assert not chk.cdr_checker("/agb/u", name)(raw)           # valid on its own topic only


def test_stamp_parts_split_time_as_the_nodes_stamp():
    from agb_common.loop_codec import stamp_parts
    from agb_common.ros_common import stamp
    for k in (0, 1, 4999, 5000, 5001, 13561, 59999, 60000, 10**7 + 3):
        t = k * 2e-4
        s = stamp(t)
        assert stamp_parts(t) == (s.sec, s.nanosec)


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_field_types_are_the_installed_definitions(name):
    """field_types (what a bag's definition must say for the fast bag reader) equals
    the installed .msg: header first, the layout's fields, the tag last."""
    from agb_common.loop_codec import field_types
    want = {"uint64": "uint64", "uint32": "uint32", "int32": "int32", "double": "float64", "boolean": "bool",
            "builtin_interfaces/Time": "builtin_interfaces/msg/Time"}
    got = getattr(msgs, name).get_fields_and_field_types()
    names = list(got)
    assert names[0] == "header" and names[-1] == "tag"
    ours = field_types(name)
    assert [f for f, _, _ in ours] == names[1:-1]
    for f, ros, n in ours:
        t = got[f]
        if n:
            base, _, rest = t.partition("[")
            assert int(rest.rstrip("]")) == n and want[base] == ros, (f, t)
        else:
            assert want[t] == ros, (f, t)

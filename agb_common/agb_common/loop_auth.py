"""Authentication of the agb loop's messages with a per-run secret key (no rclpy).

Threat (README "Start-up, pairing and threat model"): any node in the ROS
domain can read the loop's topics, so the ids of the pairing (``tag.sender``,
``tag.session``) can be copied into forged messages, and genuine messages can
be replayed. With a key shared by the run's nodes every agb message carries a
MAC in ``tag.mac``:

    mac = BLAKE2b-64(key, topic || sender || session || canonical payload)

``topic`` is the resolved topic name (a message is valid on its own topic
only), the canonical payload the header stamp and every payload field of the
message (:func:`payload`). A forged or altered message fails the check; a
replayed one fails :class:`ReplayGuard` (per topic and sender: the stamp and
step must move forward, an equal order must carry a MAC not seen yet).

The hot loop types (displacement, speed, valve command/state, bearing state,
impact force) have fixed-layout packers (a few µs); the others (statuses,
``loop_peers``, speed commands, service requests) a generic one over all
their fields. A recorder that holds only the serialised bytes checks the hot
types from the CDR tail (:func:`payload_from_cdr`): the tag is the last field
of every agb message, so the fixed fields before it sit at fixed offsets
from the end.

Key: 16..64 random bytes, stored as hex in a file readable only by its owner
(mode 0600; :func:`write_key`, :func:`read_key`).
"""
from __future__ import annotations

import hashlib
import operator
import os
import secrets
import stat
import struct
import weakref
from pathlib import Path

__all__ = ["KEY_BYTES", "KeyError_", "LoopAuth", "ReplayGuard", "new_key", "write_key", "read_key",
           "payload", "payload_from_cdr", "HOT", "order_of", "order_from_cdr", "sign_request",
           "tag_from_cdr"]

KEY_BYTES = 32
_U64 = 2**64 - 1


class KeyError_(ValueError):
    """A key file that cannot be used (missing, malformed, readable by others)."""


def new_key() -> bytes:
    """A fresh random key (32 bytes)."""
    return secrets.token_bytes(KEY_BYTES)


def write_key(path: str | Path, key: bytes | None = None) -> bytes:
    """Write ``key`` (default: a new one) as hex into ``path``, created with
    mode 0600 (refused if it exists). Returns the key."""
    key = new_key() if key is None else key
    _check_key(key, str(path))
    fd = os.open(str(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
    return key


def read_key(path: str | Path) -> bytes:
    """The key in ``path``; :class:`KeyError_` with one line if the file is
    missing, not 32..128 hex digits, or readable/writable by group or others."""
    p = Path(path)
    try:
        st = p.stat()
        text = p.read_text().strip()
    except OSError as exc:
        raise KeyError_(f"loop key file {p}: {exc.strerror or exc}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeyError_(f"loop key file {p} is accessible by group or others "
                        f"(mode {stat.S_IMODE(st.st_mode):04o}): chmod 600 {p}")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise KeyError_(f"loop key file {p}: expected hex digits (e.g. from `agb key new`)") from None
    _check_key(key, str(p))
    return key


def _check_key(key: bytes, where: str) -> None:
    if not isinstance(key, (bytes, bytearray)) or not 16 <= len(key) <= 64:
        raise KeyError_(f"loop key {where}: needs 16 to 64 bytes, got "
                        f"{len(key) if isinstance(key, (bytes, bytearray)) else type(key).__name__}")


# -- canonical payloads ---------------------------------------------------------------
# Hot types: (struct format of the fields between the header and the tag, exactly as
# XCDR1 lays them out little-endian after an 8-aligned uint64 step, 'x' = padding;
# fields of the message object in that order).
HOT: dict[str, tuple[str, tuple[str, ...]]] = {
    "DiscDisplacement": ("Qdd", ("step", "x", "y")),
    "RotorSpeed": ("Qdd", ("step", "omega", "angle")),
    "ValveCommand": ("Qdd", ("step", "ux", "uy")),
    "ImpactForce": ("Qdd", ("step", "fx", "fy")),
    "ValveState": ("Q24d4?3I", ("step", "position*4", "gap*4", "voltage*4", "command*4",
                                "effective_voltage*4", "pd_filter_state*4", "saturated*4",
                                "rejected_commands", "stale_commands", "foreign_messages")),
    "BearingState": ("Q5d??6x3dQ", ("step", "ex", "ey", "fx", "fy", "eccentricity_ratio", "touchdown",
                                    "contact", "contact_force", "friction_force", "contact_force_peak",
                                    "contact_events")),
}
_HEAD = struct.Struct("<QQiI")          # sender, session, stamp sec, stamp nanosec
_TAG = struct.Struct("<QQ8s")           # the tag: sender, session, mac (raw bytes)
_STAMP = struct.Struct("<iI")
_STEP = struct.Struct("<Q")


def _getter(fields: tuple[str, ...]):
    """A function msg -> tuple of the fields' values (arrays ``name*n`` flattened)."""
    if all("*" not in f for f in fields):
        return operator.attrgetter(*fields)
    spec = [(f.split("*")[0], "*" in f) for f in fields]

    def get(m):
        out = []
        for name, arr in spec:
            v = getattr(m, name)
            if arr:
                out.extend(v)
            else:
                out.append(v)
        return out
    return get


_PACK = {name: (struct.Struct("<" + fmt), struct.Struct("<QQiI" + fmt), _getter(f),
                operator.attrgetter("tag.sender", "tag.session", "header.stamp.sec", "header.stamp.nanosec", *f)
                if all("*" not in x for x in f) else None)
         for name, (fmt, f) in HOT.items()}
#: hot types whose CDR tail is the canonical packing byte for byte (no padding; the
#: recorder then hashes the received bytes as they are)
_VERBATIM = {name for name, (fmt, _) in HOT.items() if "x" not in fmt}
_STAMP_OF = operator.attrgetter("header.stamp.sec", "header.stamp.nanosec")
_IDS = operator.attrgetter("tag.sender", "tag.session")
_VS_ARRAYS = operator.attrgetter("position", "gap", "voltage", "command", "effective_voltage",
                                 "pd_filter_state")
_VS_HEAD = struct.Struct("<QQiIQ")
_VS_COUNT = struct.Struct("<3I")


def _valve_state(m) -> bytes:
    # the 24 float64 as the arrays' bytes (rclpy holds float64[4] as float64 numpy arrays)
    arrays = b"".join([a.tobytes() if getattr(a, "dtype", None) == _F8 else struct.pack("<4d", *a)
                       for a in _VS_ARRAYS(m)])
    return (_VS_HEAD.pack(*_IDS(m), *_STAMP_OF(m), m.step) + arrays + bytes(map(bool, m.saturated))
            + _VS_COUNT.pack(m.rejected_commands, m.stale_commands, m.foreign_messages))


try:
    import numpy as _np
    _F8 = _np.dtype("<f8")
except ImportError:  # pragma: no cover - numpy is a dependency
    _F8 = None


def _norm(v):
    if hasattr(v, "get_fields_and_field_types"):
        return [_norm(getattr(v, n)) for n in v.get_fields_and_field_types() if n != "tag"]
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    if isinstance(v, float):
        return float(v)
    return v


def payload(msg) -> bytes:
    """Canonical bytes of ``msg`` (an agb message object, tag excluded): the
    hot types' fixed layout, else a repr of all fields (floats round-trip)."""
    name = type(msg).__name__
    if name == "ValveState":
        return _valve_state(msg)
    p = _PACK.get(name)
    if p is not None:
        if p[3] is not None:                      # one C call for ids, stamp and fields
            return p[1].pack(*p[3](msg))
        return p[1].pack(*_IDS(msg), *_STAMP_OF(msg), *p[2](msg))
    return struct.pack("<QQ", *_IDS(msg)) + repr(_norm(msg)).encode()


def payload_from_cdr(typename: str, raw: bytes) -> bytes | None:
    """The :func:`payload` of a serialised hot-type message (XCDR1 little-endian,
    as Fast DDS writes it), from its bytes alone; None if ``typename`` is not a
    hot type or the encoding is another."""
    p = _PACK.get(typename)
    if p is None or raw[:2] != b"\x00\x01":
        return None
    n = len(raw) - _TAG.size - p[0].size
    if n < 12:
        return None
    end = len(raw) - _TAG.size
    head = raw[end:end + 16] + raw[4:12]       # sender, session, stamp: as _HEAD packs them
    if typename in _VERBATIM:
        return head + raw[n:end]
    return head + p[0].pack(*p[0].unpack_from(raw, n))


def tag_from_cdr(raw: bytes) -> tuple[int, int, bytes]:
    """(sender, session, mac bytes) of a serialised agb message (tag = last field)."""
    return _TAG.unpack_from(raw, len(raw) - _TAG.size)


def order_of(msg) -> int:
    """Order of a message for the replay guard: its ``step`` (the sample
    index; statuses repeat it, hence the guard's equal-order rule), else its
    header stamp [ns] (loop_peers, speed commands); 0 without either
    (service requests: one-time sender ids, see :class:`ReplayGuard`)."""
    k = getattr(msg, "step", None)
    if k is not None:
        return k
    h = getattr(msg, "header", None)
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec if h is not None else 0


def order_from_cdr(typename: str, raw: bytes) -> int | None:
    """:func:`order_of` of a serialised hot-type message (its step), else None."""
    p = _PACK.get(typename)
    if p is None or raw[:2] != b"\x00\x01":
        return None
    return _STEP.unpack_from(raw, len(raw) - _TAG.size - p[0].size)[0]


def _private(paths: tuple[str, ...], msg) -> tuple[str, ...] | None:
    """The dotted ``paths`` as the generated classes' private slots (``tag.sender`` ->
    ``_tag._sender``), if ``msg`` has them all; None otherwise. Reading the slots
    directly is one C call per message instead of a Python property per field."""
    out = []
    for path in paths:
        obj = msg
        for part in path.split("."):
            if "_" + part not in getattr(type(obj), "__slots__", ()):
                return None
            obj = getattr(obj, part)
        out.append(".".join("_" + x for x in path.split(".")))
    return tuple(out)


_IDS_STAMP = ("tag.sender", "tag.session", "header.stamp.sec", "header.stamp.nanosec")


def _fast_payload(msg):
    """A function msg -> (payload bytes, sender, session, order, mac) for the class of
    ``msg``: the same bytes as :func:`payload` and the same order as :func:`order_of`,
    with the message's fields read once (slots where the class has them)."""
    name = type(msg).__name__
    mac_path = _private(("tag.mac",), msg) or ("tag.mac",)
    if name in HOT and name != "ValveState" and _PACK[name][3] is not None:
        fields = _IDS_STAMP + HOT[name][1]
        get = operator.attrgetter(*(_private(fields, msg) or fields))
        pack, macget = _PACK[name][1].pack, operator.attrgetter(*mac_path)

        def fast(m):
            v = get(m)
            return pack(*v), v[0], v[1], v[4], macget(m)
    elif name == "ValveState":
        arrays = ("position", "gap", "voltage", "command", "effective_voltage", "pd_filter_state")
        fields = _IDS_STAMP + ("step",) + arrays + ("saturated", "rejected_commands", "stale_commands",
                                                     "foreign_messages", "tag.mac")
        get = operator.attrgetter(*(_private(fields, msg) or fields))
        head, count, f8 = _VS_HEAD.pack, _VS_COUNT.pack, _F8

        def fast(m):
            s, se, sec, ns, k, a0, a1, a2, a3, a4, a5, sat, r, st, fo, mac = get(m)
            parts = [head(s, se, sec, ns, k)]
            for a in (a0, a1, a2, a3, a4, a5):
                d = getattr(a, "dtype", None)
                parts.append(a.tobytes() if d is f8 or d == f8 else struct.pack("<4d", *a))
            try:
                b = bytes(sat)                  # bools as 0/1 (a list of bool: as bytes(map(bool, .)))
            except TypeError:
                b = b"\2"
            parts.append(b if not b.strip(b"\0\1") else bytes(map(bool, sat)))
            parts.append(count(r, st, fo))
            return b"".join(parts), s, se, k, mac
    else:
        tagget = operator.attrgetter(*(_private(("tag.sender", "tag.session", "tag.mac"), msg)
                                       or ("tag.sender", "tag.session", "tag.mac")))

        def fast(m):
            s, se, mac = tagget(m)
            return payload(m), s, se, order_of(m), mac
    return fast


_ZERO8 = b"\0" * 8
_NONZERO = 1 << 56          # the mac64 of a digest of 8 zero bytes (0 means "unsigned")
_TAG_INT = struct.Struct("<QQQ")  # the tag with the MAC as the uint64 it is
_MEMO_MAX = 256             # payloads remembered per topic (then forgotten at once)
#: (hash of the key, topic) -> {payload: mac64} shared by the LoopAuth objects of one key in a
#: process (the nodes of `agb runup`): a MAC computed with the key is not computed again;
#: a memo lives as long as a LoopAuth of its key does
_MEMOS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


class _Memo(dict):
    __slots__ = ("__weakref__",)


class LoopAuth:
    """MACs with one key: :meth:`mac` gives the 8 bytes, :meth:`mac64` the
    ``tag.mac`` value (little-endian uint64 of the same bytes, never 0).

    Hot path (cost in docs/notes/issue-16.md): a keyed BLAKE2b state per topic
    (key and topic absorbed once) copied per message; the fields read once per
    message through one C call (:func:`_fast_payload`, per class); the MAC
    written to the tag's slot; :meth:`check` returns what the replay guard needs.
    MACs this process computed with the key (signing, or a check that held) are
    remembered per topic and payload (``memo``, shared by the LoopAuth objects of
    the same key: the plant signs a displacement, the controller's, run-up's and
    recorder's checks of the same payload find its MAC). A message is accepted
    exactly when its MAC equals BLAKE2b-64 of its topic and payload under the key,
    remembered or computed; a forgery (another payload, or another MAC) is
    computed and fails as before."""

    def __init__(self, key: bytes, memo: bool = True):
        _check_key(key, "given")
        self._base = hashlib.blake2b(key=bytes(key), digest_size=8, person=b"agb-loop-v1")
        self._id = hashlib.blake2b(bytes(key), digest_size=16, person=b"agb-loop-memo").digest() if memo else None
        self._topics: dict[str, object] = {}       # topic -> the keyed state after the topic
        self._memos: dict[str, dict] = {}          # topic -> {payload: mac64}
        self._fast: dict[type, object] = {}        # message class -> _fast_payload
        self._setmac: dict[type, object] = {}      # message class -> tag mac setter

    def _state(self, topic: str):
        t = self._topics.get(topic)
        if t is None:
            t = self._base.copy()
            t.update(topic.encode() + b"\0")
            memo = None if self._id is None else _MEMOS.get((self._id, topic))
            if memo is None:
                memo = _Memo()
                if self._id is not None:
                    _MEMOS[(self._id, topic)] = memo
            self._memos[topic] = memo
            self._topics[topic] = t
        return t

    def mac(self, topic: str, data: bytes) -> bytes:
        h = (self._topics.get(topic) or self._state(topic)).copy()
        h.update(data)
        d = h.digest()
        return d if d != _ZERO8 else b"\0" * 7 + b"\1"     # 0 means "unsigned"

    def mac64(self, topic: str, data: bytes) -> int:
        h = (self._topics.get(topic) or self._state(topic)).copy()
        h.update(data)
        return int.from_bytes(h.digest(), "little") or _NONZERO

    def _remember(self, topic: str, data: bytes, mac: int) -> None:
        if self._id is None:                       # memo=False: every MAC computed
            return
        memo = self._memos[topic]
        if len(memo) >= _MEMO_MAX:
            memo.clear()
        memo[data] = mac

    def _learn(self, msg):
        cls = type(msg)
        f = self._fast[cls] = _fast_payload(msg)
        slot = _private(("tag.mac",), msg)
        if slot is not None:
            def setmac(m, v, _tag=operator.attrgetter("_tag")):
                _tag(m)._mac = v               # v is a uint64 from 8 digest bytes: no field check needed
        else:
            def setmac(m, v):
                m.tag.mac = v
        self._setmac[cls] = setmac
        return f

    def sign(self, topic: str, msg) -> int:
        """Set and return ``msg.tag.mac`` (tag.sender/session already set)."""
        cls = type(msg)
        data = (self._fast.get(cls) or self._learn(msg))(msg)[0]
        state = self._topics.get(topic) or self._state(topic)
        h = state.copy()
        h.update(data)
        m = int.from_bytes(h.digest(), "little") or _NONZERO
        self._remember(topic, data, m)
        self._setmac[cls](msg, m)
        return m

    def check(self, topic: str, msg) -> tuple[int, int, int, int] | None:
        """(sender, session, order, mac) of ``msg`` if its MAC is valid for
        ``topic`` (what :class:`ReplayGuard` needs next), else None."""
        data, sender, session, order, mac = (self._fast.get(type(msg)) or self._learn(msg))(msg)
        if mac == 0:
            return None
        state = self._topics.get(topic) or self._state(topic)
        if self._memos[topic].get(data) != mac:
            h = state.copy()
            h.update(data)
            if (int.from_bytes(h.digest(), "little") or _NONZERO) != mac:
                return None
            self._remember(topic, data, mac)
        return sender, session, order, mac

    def verify(self, topic: str, msg) -> bool:
        return self.check(topic, msg) is not None

    def verify_cdr(self, topic: str, typename: str, raw: bytes) -> bool | None:
        """Check a serialised hot-type message; None when the type needs the
        decoded message (:meth:`verify`)."""
        data = payload_from_cdr(typename, raw)
        if data is None:
            return None
        return raw[-8:] != _ZERO8 and self.mac(topic, data) == raw[-8:]

    def cdr_checker(self, topic: str, typename: str):
        """For a hot type: a function raw -> (sender, session, order, mac64) if
        the serialised message's MAC is valid for ``topic``, False if not, None if
        the bytes are not XCDR1 little-endian (decode them then; the
        recorder's check: :meth:`verify_cdr`, :func:`tag_from_cdr` and
        :func:`order_from_cdr` in one pass). None for other types."""
        p = _PACK.get(typename)
        if p is None:
            return None
        state = self._state(topic)
        memo, remember = self._memos[topic], self._remember
        size, tag_size, verbatim = p[0].size, _TAG.size, typename in _VERBATIM
        fixed, tag_unpack, step_unpack = p[0], _TAG_INT.unpack_from, _STEP.unpack_from

        def check(raw):
            if raw[:2] != b"\x00\x01":
                return None
            end = len(raw) - tag_size
            n = end - size
            if n < 12:
                return None
            sender, session, mac = tag_unpack(raw, end)
            if mac == 0:
                return False
            data = raw[end:end + 16] + raw[4:12] + (raw[n:end] if verbatim
                                                     else fixed.pack(*fixed.unpack_from(raw, n)))
            if memo.get(data) != mac:
                h = state.copy()
                h.update(data)
                if (int.from_bytes(h.digest(), "little") or _NONZERO) != mac:
                    return False
                remember(topic, data, mac)
            return sender, session, step_unpack(raw, n)[0], mac
        return check


def sign_request(auth: LoopAuth, service: str, req, session: int, sender: int | None = None):
    """Sign a service request (agb_msgs srv with a ``tag``) for ``service`` (the
    resolved name, e.g. ``/agb/set_mode``) in ``session``; ``sender`` defaults
    to a one-time random id, so identical requests are not taken for replays."""
    req.tag.sender = sender if sender is not None else (secrets.randbits(64) or 1)
    req.tag.session = session
    auth.sign(service, req)
    return req


class ReplayGuard:
    """Per (topic, sender, session): a message is new if its order (stamp) is
    greater than the last accepted one, or equal with a MAC not seen at that
    order (at most 64 at one order). Genuine agb messages never go back in time
    on a topic. State per key: [last order, its first MAC, the set of MACs seen
    at that order once there are two, else None] (no allocation per step)."""

    def __init__(self):
        self._last: dict[tuple, list] = {}

    def fresh(self, topic: str, sender: int, session: int, order: int, mac: int | bytes) -> bool:
        key = (topic, sender, session)
        last = self._last.get(key)
        if last is None:
            self._last[key] = [order, mac, None]
            return True
        if order > last[0]:
            last[0], last[1], last[2] = order, mac, None
            return True
        if order == last[0]:
            seen = last[2]
            if seen is None:
                if mac == last[1]:
                    return False
                last[2] = {last[1], mac}
                return True
            if mac not in seen and len(seen) < 64:
                seen.add(mac)
                return True
        return False

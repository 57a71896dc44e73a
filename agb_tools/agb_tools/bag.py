"""rosbag2 bags of agb runs: written in bounded chunks, read with ``rosbags``.

A bag is a folder with ``metadata.yaml`` (rosbag2 format version 9) and one
MCAP file, which ``ros2 bag info/play`` of a real Jazzy install and the
``rosbags`` and ``mcap`` libraries read. Messages are stored as the CDR bytes
rclpy received (``raw=True`` subscriptions), so nothing is re-serialised.

Writing (:class:`BagWriter`) uses :class:`agb_tools.mcap_file.ChunkedMcapWriter`:
a chunk reaches the disk when it holds 256 KiB or is 0.25 s old, so a process
killed with SIGKILL loses at most that, and :func:`recover` rebuilds the MCAP
summary and ``metadata.yaml`` from what is on disk. Message definitions are
embedded in the bag (the MCAP schemas, from the installed agb_msgs ``.msg``
files, so the RIHS01 hashes equal rclpy's).

Reading (:class:`BagReader`, :func:`read_bag`, :func:`bag_info`) goes through
``rosbags.highlevel.AnyReader`` with the typestore built from the definitions
embedded in the bag: reading needs neither agb_msgs nor ROS.

Loop checks: every agb message whose first fields are ``header`` and
``uint64 step`` carries the simulation (or rig) sample index. :class:`StepTrack`
follows it per topic -- stride, gaps, lost samples, repeats -- in the writer (the
counts go into ``metadata.yaml``'s ``custom_data``) and in :func:`bag_info`.
``ImpactForce`` is published only while a hammer pulse acts, so its gaps are
not losses.

ROS's ``/diagnostics`` and ``/parameter_events`` (run-up bags record both):
:func:`health_summary` gives per reporting node the worst and the last
diagnostic level, and per node its declared parameters and every change.
"""
from __future__ import annotations

import json
import shutil
import struct
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
import yaml

from agb_tools.mcap_file import CHUNK_BYTES, FLUSH_INTERVAL, ChunkedMcapWriter, McapError, scan
from agb_tools.mcap_file import recover as recover_mcap

__all__ = ["typestore", "new_message", "BagWriter", "BagReader", "BagError", "read_bag", "fields", "recover",
           "bag_info", "StepTrack", "step_of", "EVENT_TYPES", "CHUNK_BYTES", "FLUSH_INTERVAL", "health_summary"]

#: message types published on events, not every k-th step: gaps are not losses
#: (the statuses come every n-th step and on every change of state)
EVENT_TYPES = frozenset({"agb_msgs/msg/ImpactForce", "agb_msgs/msg/ControllerStatus",
                         "agb_msgs/msg/PlantStatus"})

_TYPESTORE = None
_LOCK = threading.Lock()
_U32, _U64 = struct.Struct("<I"), struct.Struct("<Q")


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered."""


# -- type definitions (for writing) ----------------------------------------------------------

def _agb_msg_files() -> list[Path]:
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory("agb_msgs"))
    return sorted((share / "msg").glob("*.msg"))


def typestore():
    """ROS 2 Jazzy typestore with the installed agb_msgs types registered
    (needed to *write* definitions into a bag; reading uses the bag's own)."""
    global _TYPESTORE
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    with _LOCK:
        if _TYPESTORE is None:
            ts = get_typestore(Stores.ROS2_JAZZY)
            types = {}
            for f in _agb_msg_files():
                types.update(get_types_from_msg(f.read_text(), f"agb_msgs/msg/{f.stem}"))
            ts.register(types)
            _TYPESTORE = ts
    return _TYPESTORE


def new_message(ts, msgtype: str, **values):
    """A ``msgtype`` message of typestore ``ts`` with the given field values and
    every other field at its zero value (so writers keep working when a message
    gains fields)."""
    from rosbags.interfaces import Nodetype
    _, fdefs = ts.fielddefs[msgtype]
    zero = {"bool": False, "string": "", "wstring": ""}
    args = {}
    for name, (kind, desc) in fdefs:
        if name in values:
            args[name] = values[name]
        elif kind == Nodetype.BASE:
            args[name] = zero.get(desc[0], 0)
        elif kind == Nodetype.NAME:
            args[name] = new_message(ts, desc)
        elif kind == Nodetype.ARRAY:
            (ek, ed), n = desc
            if ek == Nodetype.BASE and ed[0] not in zero:
                args[name] = np.zeros(n, dtype=_NUMPY.get(ed[0], float))
            else:
                args[name] = [new_message(ts, ed) if ek == Nodetype.NAME else zero.get(ed[0], 0)
                              for _ in range(n)]
        else:                                            # sequence
            (ek, ed), _ = desc
            args[name] = (np.zeros(0, dtype=_NUMPY.get(ed[0], float))
                          if ek == Nodetype.BASE and ed[0] not in zero else [])
    return ts.types[msgtype](**args)


_NUMPY = {"float64": np.float64, "float32": np.float32, "int8": np.int8, "uint8": np.uint8,
          "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
          "int64": np.int64, "uint64": np.uint64, "byte": np.uint8, "char": np.uint8, "octet": np.uint8}


def has_step(ts, msgtype: str) -> bool:
    """True if ``msgtype`` starts with ``std_msgs/Header header`` then ``uint64 step``."""
    try:
        fields_ = ts.fielddefs[msgtype][1]
    except KeyError:
        return False
    if len(fields_) < 2:
        return False
    (n0, t0), (n1, t1) = fields_[0], fields_[1]
    return (n0 == "header" and t0[0] == 2 and t0[1] == "std_msgs/msg/Header"
            and n1 == "step" and t1[0] == 1 and t1[1][0] == "uint64")


def _raw_decoder(ts, msgtype: str):
    from rosbags.interfaces import Nodetype

    from agb_common.loop_codec import LAYOUTS, codec, field_types
    name = msgtype.rsplit("/", 1)[-1]
    if not msgtype.startswith("agb_msgs/") or name not in LAYOUTS:
        return None
    try:
        fdefs = ts.fielddefs[msgtype][1]
        header = ts.fielddefs["std_msgs/msg/Header"][1]
        tag = ts.fielddefs["agb_msgs/msg/LoopTag"][1]
        stamp = ts.fielddefs["builtin_interfaces/msg/Time"][1]
    except KeyError:
        return None
    base = Nodetype.BASE
    want = [("header", (Nodetype.NAME, "std_msgs/msg/Header"))]
    for f, ros, n in field_types(name):
        if "/" in ros:                             # a nested message (builtin_interfaces/msg/Time)
            want.append((f, (Nodetype.NAME, ros)))
        else:
            want.append((f, (Nodetype.ARRAY, ((base, (ros, 0)), n)) if n else (base, (ros, 0))))
    want.append(("tag", (Nodetype.NAME, "agb_msgs/msg/LoopTag")))
    if (list(fdefs) != want
            or list(header) != [("stamp", (Nodetype.NAME, "builtin_interfaces/msg/Time")),
                                ("frame_id", (base, ("string", 0)))]
            or list(stamp) != [("sec", (base, ("int32", 0))), ("nanosec", (base, ("uint32", 0)))]
            or list(tag) != [(f, (base, ("uint64", 0))) for f in ("sender", "session", "mac")]):
        return None
    return codec(name).decode


def step_of(raw: bytes) -> int:
    """The ``step`` of a little-endian CDR message laid out as ``header`` (stamp:
    int32 + uint32, frame_id: uint32 length + bytes) then ``uint64 step`` (8-byte
    aligned from the end of the 4-byte encapsulation header)."""
    n, = _U32.unpack_from(raw, 12)
    return _U64.unpack_from(raw, 4 + ((12 + n + 7) & ~7))[0]


class StepTrack:
    """Follows the step index of one topic: stride (smallest positive step
    difference seen), gaps (difference > stride), samples lost, repeated or
    backward steps. ``event`` topics (published on events) count no losses.
    ``lost`` is exact (from the span and the count); if the stride is refined
    late (the first difference was itself a gap) the samples before are
    reported as one gap interval."""

    MAX_GAPS = 50        # gap intervals kept for the report (all are counted)

    def __init__(self, event: bool = False):
        self.event = event
        self.first = self.last = None
        self.received = 0
        self.stride = None
        self.repeats = 0                  # step <= the previous one (duplicate or reordered)
        self.gaps: list[tuple[int, int]] = []
        self.n_gaps = 0

    def add(self, k: int) -> bool:
        """Record step ``k``; True if it follows the previous one with a gap."""
        last = self.last
        self.received += 1
        if last is None:
            self.first = self.last = k
            return False
        d = k - last
        if d == self.stride:
            self.last = k
            return False
        if d <= 0:
            self.repeats += 1
            return False
        if self.stride is None or d < self.stride:
            refined = self.stride is not None
            self.stride, self.last = d, k
            self.gaps, self.n_gaps = [], 0
            if refined and self.lost:             # what looked regular before had gaps
                self.gaps, self.n_gaps = [(self.first, last)], 1
            return bool(self.n_gaps) and not self.event
        self.last = k
        self.n_gaps += 1
        if len(self.gaps) < self.MAX_GAPS:
            self.gaps.append((last, k))
        return not self.event

    @property
    def lost(self) -> int:
        """Samples missing between the first and the last step (0 for event topics)."""
        if self.event or self.stride is None:
            return 0
        expected = (self.last - self.first) // self.stride + 1
        return max(0, expected - (self.received - self.repeats))

    def report(self) -> dict:
        return {"first_step": self.first, "last_step": self.last, "stride": self.stride,
                "received": self.received, "lost": self.lost, "gaps": 0 if self.event else self.n_gaps,
                "gap_intervals": [] if self.event else [list(g) for g in self.gaps],
                "repeats": self.repeats, "event_topic": self.event}


# -- writing -----------------------------------------------------------------------------------

class BagWriter:
    """Write raw CDR messages of several topics into one rosbag2 (MCAP) bag.

    ``topics`` maps topic -> type (more can be added with :meth:`add_topic`).
    ``chunk_bytes`` / ``flush_interval``: the SIGKILL loss bound (module doc).
    ``counts`` per topic and ``tracks`` (:class:`StepTrack`) are live."""

    def __init__(self, path: str | Path, topics: dict[str, str], overwrite: bool = False,
                 chunk_bytes: int = CHUNK_BYTES, flush_interval: float = FLUSH_INTERVAL):
        self.path = Path(path)
        if self.path.exists():
            if not overwrite:
                raise BagError(f"bag {self.path} exists already (choose another path or overwrite)")
            shutil.rmtree(self.path)
        self.path.mkdir(parents=True)
        self.ts = typestore()
        self.file = self.path / f"{self.path.name}.mcap"
        self._mcap = ChunkedMcapWriter(self.file, chunk_bytes=chunk_bytes, flush_interval=flush_interval)
        self._schemas: dict[str, int] = {}
        self._conns: dict[str, tuple] = {}        # topic -> (channel id, StepTrack or None)
        self.types: dict[str, str] = {}
        self.qos: dict[str, list] = {}
        self.counts: dict[str, int] = {}
        self.tracks: dict[str, StepTrack] = {}
        self.t_first = self.t_last = None
        self.closed = False
        for topic, msgtype in topics.items():
            self.add_topic(topic, msgtype)

    def add_topic(self, topic: str, msgtype: str, qos: list[dict] | None = None) -> None:
        """Add a topic (its definition goes to the file at once); ``qos``: offered
        QoS profiles in rosbag2's v9 form, for ``ros2 bag play``."""
        if topic in self._conns:
            return
        if msgtype not in self.ts.fielddefs:
            raise BagError(f"{topic}: unknown message type {msgtype!r}")
        sid = self._schemas.get(msgtype)
        if sid is None:
            msgdef, _ = self.ts.generate_msgdef(msgtype, ros_version=2)
            sid = self._schemas[msgtype] = self._mcap.add_schema(msgtype, "ros2msg", msgdef.encode())
        qos = list(qos or [])
        cid = self._mcap.add_channel(sid, topic, "cdr", {
            "offered_qos_profiles": yaml.safe_dump(qos, default_flow_style=False).strip() if qos else "",
            "topic_type_hash": self.ts.hash_rihs01(msgtype)})
        track = None
        if has_step(self.ts, msgtype):
            track = self.tracks[topic] = StepTrack(event=msgtype in EVENT_TYPES)
        self._conns[topic] = (cid, track)
        self.types[topic] = msgtype
        self.qos[topic] = qos
        self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, raw: bytes) -> bool:
        """Append one message; returns True if its step follows a gap (a loss)."""
        if self.closed:
            return False
        cid, track = self._conns[topic]
        t_ns = int(t_ns)
        self._mcap.write(cid, t_ns, raw)
        self.counts[topic] += 1
        if self.t_first is None:
            self.t_first = t_ns
        self.t_last = t_ns
        if track is not None and raw[1] == 1:          # little-endian CDR
            return track.add(step_of(raw))
        return False

    def writer(self, topic: str):
        """:meth:`write` bound to one topic (the recorder's per-message path: the
        topic's channel, counters and step track looked up once)."""
        cid, track = self._conns[topic]
        mcap_write, counts, add = self._mcap.write, self.counts, track.add if track is not None else None

        def write(t_ns: int, raw: bytes) -> bool:
            if self.closed:
                return False
            t_ns = int(t_ns)
            mcap_write(cid, t_ns, raw)
            counts[topic] += 1
            if self.t_first is None:
                self.t_first = t_ns
            self.t_last = t_ns
            if add is not None and raw[1] == 1:          # little-endian CDR
                return add(step_of(raw))
            return False
        return write

    def flush_if_due(self) -> None:
        """Write the pending chunk if it is ``flush_interval`` old (call from a timer)."""
        if not self.closed:
            self._mcap.flush_if_due()

    def loop_checks(self) -> dict:
        return {t: tr.report() for t, tr in self.tracks.items()}

    def close(self, custom: dict[str, str] | None = None) -> None:
        """Write the last chunk, the MCAP summary and ``metadata.yaml`` (atomically)."""
        if self.closed:
            return
        self.closed = True
        data = {"agb.loop_checks": json.dumps(self.loop_checks(), separators=(",", ":")),
                "agb.writer": f"agb_tools.bag, chunks of {self._mcap.chunk_bytes} B or "
                              f"{self._mcap.flush_interval} s"}
        data.update(custom or {})
        topics = [(t, self.types[t], self.ts.hash_rihs01(self.types[t]), self.counts[t], self.qos[t])
                  for t in self._conns]
        meta = _metadata(self.file.name, topics, self.t_first, self.t_last, data)
        self._mcap.close({"rosbag2": {"serialized_metadata": _serialized(meta)}})
        _write_metadata(self.path, meta)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _metadata(file_name: str, topics, t_first, t_last, custom: dict[str, str]) -> dict:
    """rosbag2 ``metadata.yaml`` (format version 9) as a dict."""
    count = sum(n for _, _, _, n, _ in topics)
    start = int(t_first or 0)
    duration = int(t_last - t_first) if count and t_last is not None else 0
    return {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": [file_name],
        "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t, "type": ty, "serialization_format": "cdr",
                                "offered_qos_profiles": qos, "type_description_hash": h},
             "message_count": n} for t, ty, h, n, qos in topics],
        "compression_format": "", "compression_mode": "",
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": dict(custom), "ros_distro": "jazzy"}}


def _serialized(meta: dict) -> str:
    return yaml.safe_dump(meta["rosbag2_bagfile_information"], default_flow_style=False)


def _write_metadata(folder: Path, meta: dict) -> None:
    tmp = folder / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(meta, default_flow_style=False))
    tmp.replace(folder / "metadata.yaml")


# -- recovery ----------------------------------------------------------------------------------

def _mcap_file(path: Path) -> Path:
    if not path.is_dir():
        raise BagError(f"{path}: not a bag folder")
    files = sorted(path.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{path}: expected one .mcap file in the bag folder, found {len(files)}")
    return files[0]


def recover(path: str | Path) -> dict:
    """Make an interrupted bag complete: rebuild the MCAP summary/indexes
    (:func:`agb_tools.mcap_file.recover`) and ``metadata.yaml`` from what is
    on disk. Returns what was found and kept. A complete bag is left alone."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    path = Path(path)
    mfile = _mcap_file(path)
    had_meta = (path / "metadata.yaml").exists()
    before = mfile.stat().st_size
    try:
        sc = scan(mfile)
    except McapError as exc:
        raise BagError(str(exc)) from None
    if sc.complete and had_meta:
        return {"bag": str(path), "changed": False, "message": "bag is complete; nothing to do"}
    if sc.profile != "ros2":
        raise BagError(f"{mfile}: MCAP profile {sc.profile!r}, not a ROS 2 bag")
    st = sc.state
    ts = get_typestore(Stores.EMPTY)
    topics, cut = [], before - sc.keep
    for cid, (sid, topic, _enc, md) in st.channels.items():
        name, _, msgdef = st.schemas[sid]
        h = md.get("topic_type_hash", "")
        if not h:
            ts.register(get_types_from_msg(msgdef.decode(), name))
            h = ts.hash_rihs01(name)
        qos = yaml.safe_load(md.get("offered_qos_profiles") or "[]") or []
        topics.append((topic, name, h, st.counts.get(cid, 0), qos if isinstance(qos, list) else []))
    total = sum(st.counts.values())
    custom = {"agb.recovered": json.dumps({"bytes_cut": cut, "chunks_kept": len(st.chunks),
                                           "problem": sc.problem or "file ends inside a record"
                                           if cut else sc.problem})}
    meta = _metadata(mfile.name, topics, st.t0 if total else None, st.t1 if total else None, custom)
    if not sc.complete:
        try:
            recover_mcap(mfile, {"rosbag2": {"serialized_metadata": _serialized(meta)}})
        except McapError as exc:
            raise BagError(str(exc)) from None
    # the loop checks of what was kept, computed from the messages
    _write_metadata(path, meta)
    checks = _loop_checks(path)
    meta["rosbag2_bagfile_information"]["custom_data"]["agb.loop_checks"] = json.dumps(
        checks, separators=(",", ":"))
    _write_metadata(path, meta)
    return {"bag": str(path), "changed": True, "messages": total, "chunks": len(st.chunks),
            "bytes_cut": cut, "file_was_complete": sc.complete, "had_metadata": had_meta,
            "problem": sc.problem, "loop_checks": checks,
            "message": f"kept {total} messages in {len(st.chunks)} chunks, cut {cut} bytes"
                       + (f" ({sc.problem})" if sc.problem else "")}


# -- reading -----------------------------------------------------------------------------------

class _McapIndex:
    """The messages of an indexed MCAP file with uncompressed chunks, read from its summary's
    chunk indexes (issue 10: the main job reads each run-up's bag after the run). Order: as
    rosbags' McapReader gives them -- each chunk's messages stably sorted by log time, the
    chunks merged by (log time, chunk offset) -- i.e. a stable sort of the file by log time.
    :meth:`open` gives None for anything else (compressed chunks, no summary, a bad footer),
    and the caller reads with rosbags."""

    _CHUNK_INDEX = struct.Struct("<QQQQ")
    _MSG = struct.Struct("<HIQ")            # a message's channel, sequence, log time

    def __init__(self, path: Path, channels: dict[int, str], chunks: list[tuple[int, int, int, int]]):
        self.path, self.channels, self.chunks = path, channels, chunks     # chunks: (t0, t1, start, length)

    @classmethod
    def open(cls, path: Path) -> _McapIndex | None:
        from agb_tools.mcap_file import OP_CHANNEL, OP_CHUNK_INDEX, _definition, _State, _valid_footer
        u32, u64 = struct.Struct("<I"), struct.Struct("<Q")
        try:
            with open(path, "rb") as f:
                size = f.seek(0, 2)
                if size < 8 + 37:
                    return None
                f.seek(size - 37)
                tail = f.read(37)
                if not _valid_footer(tail):
                    return None
                summary_start, offsets_start = struct.unpack_from("<QQ", tail, 9)
                if not 8 <= summary_start <= size - 37:
                    return None
                f.seek(summary_start)
                end = offsets_start if summary_start < offsets_start <= size - 37 else size - 37
                summary = f.read(end - summary_start)
        except OSError:
            return None
        defs = _State()                    # the channel records, read as mcap_file's scan reads them
        chunks = []
        pos, n = 0, len(summary)
        try:
            while pos + 9 <= n:
                op, length = summary[pos], u64.unpack_from(summary, pos + 1)[0]
                body = pos + 9
                if op == OP_CHANNEL:
                    _definition(op, summary[body:body + length], defs)
                elif op == OP_CHUNK_INDEX:
                    t0, t1, start, clen = cls._CHUNK_INDEX.unpack_from(summary, body)
                    p = body + 32
                    p += 4 + u32.unpack_from(summary, p)[0] + 8      # message index offsets, their length
                    k = u32.unpack_from(summary, p)[0]
                    if k:                                          # compressed: rosbags decompresses
                        return None
                    chunks.append((t0, t1, start, clen))
                pos = body + length
        except (struct.error, UnicodeDecodeError):
            return None
        channels = {cid: ch[1] for cid, ch in defs.channels.items()}     # channel id -> topic
        if not channels:
            return None
        chunks.sort(key=lambda c: c[2])
        return cls(path, channels, chunks)

    def topics(self) -> set[str]:
        return set(self.channels.values())

    def _chunk(self, f, start: int, length: int, want: dict[int, str]) -> list[tuple[int, str, bytes]]:
        """(log time, topic, data) of the wanted channels in one chunk, stably sorted by log time."""
        import zlib

        from agb_tools.mcap_file import _REC, OP_CHUNK, OP_MESSAGE
        f.seek(start)
        rec = f.read(length)
        if len(rec) != length or rec[0] != OP_CHUNK:
            raise BagError(f"{self.path}: chunk at {start} cut or not a chunk record")
        crc = struct.unpack_from("<I", rec, 9 + 24)[0]
        k = struct.unpack_from("<I", rec, 9 + 28)[0]
        p = 9 + 32 + k
        rlen = struct.unpack_from("<Q", rec, p)[0]
        records = rec[p + 8:p + 8 + rlen]
        if len(records) != rlen or (crc and zlib.crc32(records) != crc):
            raise BagError(f"{self.path}: chunk at {start}: checksum mismatch or cut")
        out, rec_head, msg_head = [], _REC.unpack_from, self._MSG.unpack_from
        pos, ordered, last = 0, True, -1
        while pos + 9 <= rlen:
            op, ln = rec_head(records, pos)
            if op == OP_MESSAGE:                           # message: channel, sequence, log time, ...
                cid, _, t = msg_head(records, pos + 9)
                topic = want.get(cid)
                if topic is not None:
                    out.append((t, topic, records[pos + 31:pos + 9 + ln]))
                    if t < last:
                        ordered = False
                    last = t
            pos += 9 + ln
        if not ordered:
            out.sort(key=lambda m: m[0])                   # stable: ties keep the file order
        return out

    def messages(self, topics: set[str]) -> Iterator[tuple[str, int, bytes]]:
        want = {cid: t for cid, t in self.channels.items() if t in topics}
        if not want:
            return
        with open(self.path, "rb") as f:
            if all(a[1] <= b[0] for a, b in zip(self.chunks, self.chunks[1:])):
                # chunks in time order (a writer's file): chunk after chunk is the merge
                for _, _, start, length in self.chunks:
                    for t, topic, data in self._chunk(f, start, length, want):
                        yield topic, t, data
                return
            import heapq

            def source(t0, start, length):
                yield t0, 0, None, None                    # read the chunk when the merge gets here
                for t, topic, data in self._chunk(f, start, length, want):
                    yield t, start, topic, data
            for t, _, topic, data in heapq.merge(*(source(t0, start, length) for t0, _, start, length
                                                   in self.chunks), key=lambda m: (m[0], m[1])):
                if topic is not None:
                    yield topic, t, data


class BagReader:
    """A complete bag opened with rosbags' AnyReader; the typestore comes from
    the definitions embedded in the bag (no agb_msgs needed)."""

    def __init__(self, path: str | Path):
        from rosbags.highlevel import AnyReader
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"{self.path}: no such bag")
        if not (self.path / "metadata.yaml").exists():
            raise BagError(f"{self.path}: not a complete rosbag2 bag (no metadata.yaml; "
                           f"was the recording interrupted? `agb bag recover {self.path}` rebuilds it)")
        try:
            self._r = AnyReader([self.path])
            self._r.open()
        except Exception as exc:     # rosbags raises several kinds on a damaged bag
            raise BagError(f"{self.path}: cannot read the bag: {exc}") from None
        self.connections = list(self._r.connections)
        self.topics = {c.topic: c.msgtype for c in self.connections}
        self.counts = {c.topic: c.msgcount for c in self.connections}
        self.typestore = self._r.typestore
        self.start_ns = self._r.start_time if sum(self.counts.values()) else 0
        meta = yaml.safe_load((self.path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        self.custom = meta.get("custom_data") or {}
        files = meta.get("relative_file_paths") or []
        self._mcap_path = (self.path / files[0] if len(files) == 1 and str(files[0]).endswith(".mcap")
                           and not meta.get("compression_format") else None)
        self._index: _McapIndex | None | bool = False          # False: not looked at yet

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, t_ns, raw CDR) in time order (rosbags' order: by log time, ties in file
        order). An indexed single-file MCAP bag with uncompressed chunks (what BagWriter and
        recover write) is read by :class:`_McapIndex`, ~5x cheaper per message than rosbags'
        reader and in the same order; any other bag through rosbags."""
        want = None if topics is None else set(topics)
        conns = [c for c in self.connections if want is None or c.topic in want]
        if not conns:
            return
        if self._index is False:
            self._index = _McapIndex.open(self._mcap_path) if self._mcap_path is not None else None
        if self._index is not None and self._index.topics() >= {c.topic for c in self.connections}:
            yield from self._index.messages({c.topic for c in conns})
            return
        for c, t, raw in self._r.messages(connections=conns):
            yield c.topic, t, raw

    def decoded(self, topics: Iterable[str] | None = None):
        """(topic, t_ns, message) in time order, decoded with the bag's definitions."""
        des, types = self.deserialize, self.topics
        for topic, t, raw in self.messages(topics):
            yield topic, t, des(raw, types[topic])

    def has_step(self, topic: str) -> bool:
        return has_step(self.typestore, self.topics[topic])

    def raw_decoder(self, topic: str):
        """For a loop type (agb_common.loop_codec) whose definition in this bag is the
        codec's layout: its ``Codec.decode`` (raw little-endian CDR -> ``(sec, nanosec,
        frame_id, *fields, sender, session, mac)``, about 10x cheaper than decoding a
        message object); None for any other type or definition (decode those with
        :meth:`deserialize`). Bytes with ``raw[1] != 1`` (big-endian) need :meth:`deserialize`."""
        return _raw_decoder(self.typestore, self.topics[topic])

    def deserialize(self, raw: bytes, msgtype: str):
        """A message decoded with the bag's own definition of ``msgtype``."""
        return self._r.deserialize(raw, msgtype)

    @property
    def end_ns(self) -> int:
        """Log time of the last message [ns] (0 for an empty bag)."""
        return self._r.end_time - 1 if sum(self.counts.values()) else 0

    def close(self) -> None:
        if self._r is not None:
            self._r.close()
            self._r = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> dict[str, list]:
    """Decoded messages per topic: ``{topic: [(t_ns, msg), ...]}`` (holds the
    whole bag in memory: for tests and small bags; analyses stream instead)."""
    with BagReader(path) as r:
        want = list(r.topics) if topics is None else [t for t in topics if t in r.topics]
        out: dict[str, list] = {t: [] for t in want}
        for topic, t, msg in r.decoded(want):
            out[topic].append((t, msg))
    return out


def fields(records: list, *names: str) -> dict[str, np.ndarray]:
    """Columns of the decoded messages: ``fields(recs, "step", "x")``."""
    return {n: np.array([getattr(m, n) for _, m in records]) for n in names}


def _loop_checks(path: Path) -> dict:
    with BagReader(path) as r:
        tracks = {t: StepTrack(event=ty in EVENT_TYPES) for t, ty in r.topics.items() if r.has_step(t)}
        for topic, _, raw in r.messages(list(tracks)):
            if raw[1] == 1:
                tracks[topic].add(step_of(raw))
            else:                                         # big-endian CDR: decode
                tracks[topic].add(int(r.deserialize(raw, r.topics[topic]).step))
    return {t: tr.report() for t, tr in tracks.items()}


DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
PARAMETER_EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"
_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def _level(v) -> int:
    return v[0] if isinstance(v, (bytes, bytearray)) else int(v)


def parameter_value(v):
    """A decoded rcl_interfaces/ParameterValue as a plain Python value (None if not set)."""
    field = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
             5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
             8: "double_array_value", 9: "string_array_value"}.get(int(v.type))
    if field is None:
        return None
    x = getattr(v, field)
    return [y.item() if hasattr(y, "item") else y for y in x] if int(v.type) >= 5 else x


def health_summary(reader: BagReader) -> dict:
    """From a bag's ``/diagnostics`` and ``/parameter_events`` (any topics of those types):
    ``{"diagnostics": {status name: {reports, worst, worst_message, last, last_message}},
    "parameters": {node: {declared, changed: [{t, name, value}], deleted}}}`` (levels as names;
    times in s of the bag's clock). Empty dicts when the bag has neither."""
    want = [t for t, ty in reader.topics.items() if ty in (DIAGNOSTICS_TYPE, PARAMETER_EVENT_TYPE)]
    diag: dict[str, dict] = {}
    params: dict[str, dict] = {}
    for topic, t_ns, msg in reader.decoded(want):
        if reader.topics[topic] == DIAGNOSTICS_TYPE:
            for s in msg.status:
                lvl = _level(s.level)
                d = diag.setdefault(s.name, {"reports": 0, "worst": "OK", "worst_message": "", "_worst": -1,
                                             "last": "OK", "last_message": ""})
                d["reports"] += 1
                if lvl > d["_worst"]:
                    d["_worst"], d["worst"], d["worst_message"] = lvl, _LEVELS.get(lvl, str(lvl)), s.message
                d["last"], d["last_message"] = _LEVELS.get(lvl, str(lvl)), s.message
        else:
            p = params.setdefault(msg.node, {"declared": 0, "changed": [], "deleted": 0})
            p["declared"] += len(msg.new_parameters)
            p["deleted"] += len(msg.deleted_parameters)
            p["changed"] += [{"t": t_ns * 1e-9, "name": c.name, "value": parameter_value(c.value)}
                             for c in msg.changed_parameters]
    for d in diag.values():
        del d["_worst"]
    return {"diagnostics": dict(sorted(diag.items())), "parameters": dict(sorted(params.items()))}


def bag_info(path: str | Path, checks: bool = True) -> dict:
    """What ``agb bag info`` prints: topics, types, counts, time range, loop
    checks (step gaps) and whether the bag is complete. An incomplete bag
    (no ``metadata.yaml`` or no MCAP summary) is described from a scan of its
    MCAP file, without changing it."""
    path = Path(path)
    mfile = _mcap_file(path)
    info: dict = {"bag": str(path), "file": mfile.name, "bytes": mfile.stat().st_size}
    try:
        sc = scan(mfile)
    except McapError as exc:
        return {**info, "complete": False, "status": f"unreadable: {exc}", "topics": []}
    has_meta = (path / "metadata.yaml").exists()
    info["complete"] = sc.complete and has_meta
    if not info["complete"]:
        st = sc.state
        total = sum(st.counts.values())
        why = []
        if not has_meta:
            why.append("no metadata.yaml")
        if not sc.complete:
            why.append(f"MCAP without summary/footer, {sc.size - sc.keep} bytes past the last intact chunk")
        info.update({"status": f"incomplete ({'; '.join(why)}): run `agb bag recover {path}`",
                     "messages": total, "recoverable_messages": total,
                     "start_ns": st.t0 if total else None, "end_ns": st.t1 if total else None,
                     "topics": [{"topic": topic, "type": st.schemas[sid][0] if sid in st.schemas else "",
                                 "count": st.counts.get(cid, 0)}
                                for cid, (sid, topic, _, _) in st.channels.items()]})
        return info
    with BagReader(path) as r:
        counts = r.counts
        total = sum(counts.values())
        t0 = r.start_ns if total else None
        t1 = r.end_ns if total else None
        info.update({"messages": total, "start_ns": t0, "end_ns": t1,
                     "duration_s": (t1 - t0) * 1e-9 if total else 0.0,
                     "topics": [{"topic": t, "type": ty, "count": counts[t],
                                 "rate_hz": counts[t] / ((t1 - t0) * 1e-9) if total and t1 > t0 else None}
                                for t, ty in sorted(r.topics.items())]})
        recorded = r.custom.get("agb.loop_checks")
        recovered = r.custom.get("agb.recovered")
        info["health"] = health_summary(r)
    info["recovered"] = json.loads(recovered) if recovered else None
    info["recorder_loop_checks"] = json.loads(recorded) if recorded else None
    if checks:
        lc = _loop_checks(path)
        info["loop_checks"] = lc
        periodic = {t: c for t, c in lc.items() if not c["event_topic"]}
        lost = sum(c["lost"] for c in periodic.values())
        repeats = sum(c["repeats"] for c in periodic.values())
        info["lost_samples"], info["repeated_samples"] = lost, repeats
        bad = [t for t, c in periodic.items() if c["lost"] or c["repeats"]]
        info["status"] = ("complete" + (" (recovered)" if info["recovered"] else "")
                          + (f"; {lost} samples lost, {repeats} repeated on {', '.join(bad)}" if bad
                             else "; no step gaps"))
    else:
        info["status"] = "complete" + (" (recovered)" if info["recovered"] else "")
    return info


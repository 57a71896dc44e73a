"""rosbag2 bags of agb runs, written and read with ``rosbags`` (no rosbag2 here).

Bags are rosbag2 format version 9 with MCAP storage, which ``ros2 bag info``
and ``ros2 bag play`` of a real Jazzy install read. Messages are stored as the
CDR bytes rclpy received (``raw=True`` subscriptions), so nothing is
re-serialised. The agb_msgs definitions are registered in the typestore from
the installed ``.msg`` files (ament index), so the RIHS01 type hashes in the
bag equal rclpy's.

A :class:`BagWriter` is closed by its owner on every exit path (the nodes'
``close()``, context manager, SIGINT/SIGTERM through ``run_node``), which
writes the MCAP summary and ``metadata.yaml``; :func:`read_bag` refuses a bag
without ``metadata.yaml`` with a clear message.
"""
from __future__ import annotations

import threading
from pathlib import Path
from typing import Iterable

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ["typestore", "BagWriter", "read_bag", "BagError"]

_TYPESTORE = None
_LOCK = threading.Lock()


class BagError(RuntimeError):
    """A bag cannot be written or read."""


def _agb_msg_files() -> list[Path]:
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory("agb_msgs"))
    return sorted((share / "msg").glob("*.msg"))


def typestore():
    """ROS 2 Jazzy typestore with the agb_msgs types registered."""
    global _TYPESTORE
    with _LOCK:
        if _TYPESTORE is None:
            ts = get_typestore(Stores.ROS2_JAZZY)
            types = {}
            for f in _agb_msg_files():
                types.update(get_types_from_msg(f.read_text(), f"agb_msgs/msg/{f.stem}"))
            ts.register(types)
            _TYPESTORE = ts
    return _TYPESTORE


class BagWriter:
    """Write raw CDR messages of several topics into one rosbag2 (MCAP) bag."""

    def __init__(self, path: str | Path, topics: dict[str, str], overwrite: bool = False):
        self.path = Path(path)
        if self.path.exists():
            if not overwrite:
                raise BagError(f"bag {self.path} exists already (choose another path or overwrite)")
            import shutil
            shutil.rmtree(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.ts = typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._conns = {}
        self.counts: dict[str, int] = {}
        for topic, msgtype in topics.items():
            self.add_topic(topic, msgtype)
        self.closed = False

    def add_topic(self, topic: str, msgtype: str) -> None:
        if topic not in self._conns:
            self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.ts)
            self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, raw: bytes) -> None:
        if self.closed:
            return
        self._writer.write(self._conns[topic], int(t_ns), bytes(raw))
        self.counts[topic] += 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> dict[str, list]:
    """Decoded messages per topic: ``{topic: [(t_ns, msg), ...]}``."""
    path = Path(path)
    if not (path / "metadata.yaml").exists():
        raise BagError(f"{path}: not a complete rosbag2 bag (no metadata.yaml; "
                       "was the recording interrupted before it was closed?)")
    ts = typestore()
    want = set(topics) if topics is not None else None
    out: dict[str, list] = {}
    with Reader(path) as reader:
        conns = [c for c in reader.connections if want is None or c.topic in want]
        for c in conns:
            out.setdefault(c.topic, [])
        for conn, t_ns, raw in reader.messages(connections=conns):
            out[conn.topic].append((t_ns, ts.deserialize_cdr(raw, conn.msgtype)))
    return out


def fields(records: list, *names: str) -> dict[str, np.ndarray]:
    """Columns of the decoded messages: ``fields(recs, "step", "x")``."""
    return {n: np.array([getattr(m, n) for _, m in records]) for n in names}

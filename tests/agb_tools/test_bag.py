"""Bags without ROS: the bounded-chunk MCAP writer, loop checks, recovery of a
cut file, reading with the bag's own definitions, and the playback schedule.

Two independent readers check every file: rosbags (AnyReader, what agb reads
with) and the ``mcap`` package with CRC validation and its own ROS 2 decoder."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from agb_tools.bag import (
    BagError,
    BagReader,
    BagWriter,
    StepTrack,
    bag_info,
    new_message,
    read_bag,
    recover,
    step_of,
    typestore,
)
from agb_tools.mcap_file import ChunkedMcapWriter

DISP, SPEED, FORCE = "agb_msgs/msg/DiscDisplacement", "agb_msgs/msg/RotorSpeed", "agb_msgs/msg/ImpactForce"


def _raw(ts, msgtype, k, **values):
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    t = k * 200_000
    h = H(stamp=T(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000), frame_id="disc")
    return bytes(ts.serialize_cdr(new_message(ts, msgtype, header=h, step=k, **values), msgtype))


def _write(path, steps, force_steps=(), **kw):
    ts = typestore()
    w = BagWriter(path, {"/a/displacement": DISP, "/a/speed": SPEED, "/a/impact_force": FORCE}, **kw)
    for k in steps:
        t = k * 200_000
        if k in force_steps:
            w.write("/a/impact_force", t, _raw(ts, FORCE, k, fx=1.0 + k, fy=0.0))
        w.write("/a/speed", t, _raw(ts, SPEED, k, omega=300.0, angle=(0.06 * k) % (2 * np.pi)))
        w.write("/a/displacement", t, _raw(ts, DISP, k, x=1e-6 * k, y=-2e-6))
    return w


def _mcap_messages(bag):
    """(topic, step) of every message, read by the mcap package with CRC validation."""
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory
    (f,) = bag.glob("*.mcap")
    assert sum(1 for _ in StreamReader(str(f), validate_crcs=True).records) > 0
    with open(f, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        out = [(ch.topic, int(m.step)) for _, ch, _, m in r.iter_decoded_messages()]
        stats = r.get_summary().statistics
    assert stats.message_count == len(out)
    return out


def test_step_of_reads_the_cdr_layout():
    ts = typestore()
    for k in (0, 1, 255, 65_537, 2 ** 40 + 3):
        assert step_of(_raw(ts, DISP, k, x=0.5, y=0.25)) == k
        assert step_of(_raw(ts, FORCE, k, fx=1.0, fy=2.0)) == k


def test_written_bag_is_read_alike_by_rosbags_and_mcap(tmp_path):
    w = _write(tmp_path / "b", range(3000), force_steps={1000, 1001, 1002})
    w.close()
    bag = read_bag(tmp_path / "b")
    assert [m.step for _, m in bag["/a/displacement"]] == list(range(3000))
    assert [m.x for _, m in bag["/a/displacement"]][5] == 1e-6 * 5          # the bytes, not re-serialised
    assert [m.fx for _, m in bag["/a/impact_force"]] == [1001.0, 1002.0, 1003.0]
    via_mcap = _mcap_messages(tmp_path / "b")
    assert sorted(via_mcap) == sorted((t, m.step) for t, recs in bag.items() for _, m in recs)
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["message_count"] == 6003
    ts = typestore()
    for t in meta["topics_with_message_count"]:         # the hash rclpy and ros2 bag check
        assert t["topic_metadata"]["type_description_hash"] == ts.hash_rihs01(t["topic_metadata"]["type"])
    assert meta["duration"]["nanoseconds"] == 2999 * 200_000


def test_loop_checks_count_gaps_and_repeats(tmp_path):
    steps = [k for k in range(2000) if k not in (100, 101, 102, 1500)] + [1999, 1998]
    w = _write(tmp_path / "b", steps, force_steps={10, 11, 500})
    w.close()
    info = bag_info(tmp_path / "b")
    d = info["loop_checks"]["/a/displacement"]
    assert (d["lost"], d["gaps"], d["repeats"], d["stride"]) == (4, 2, 2, 1)
    assert d["gap_intervals"] == [[99, 103], [1499, 1501]]
    f = info["loop_checks"]["/a/impact_force"]
    assert f["event_topic"] and f["lost"] == 0 and f["received"] == 3      # pulses are not losses
    assert info["lost_samples"] == 8 and info["complete"] and "8 samples lost" in info["status"]
    # the writer counted the same while recording
    assert info["recorder_loop_checks"]["/a/speed"]["lost"] == 4


def test_step_track_finds_a_gap_in_its_first_difference():
    tr = StepTrack()
    for k in (0, 5, 6, 7, 8):
        tr.add(k)
    assert tr.stride == 1 and tr.lost == 4 and tr.n_gaps == 1
    tr = StepTrack()
    for k in range(0, 50, 5):              # bearing_state: every 5th step
        tr.add(k)
    assert tr.stride == 5 and tr.lost == 0


def test_sigkill_loses_at_most_the_pending_chunk(tmp_path):
    """What a killed process leaves is what it had written to the kernel: the
    folder copied while the writer is open. Recovered, it holds every message
    but those of the pending chunk, which is at most ``chunk_bytes``."""
    w = _write(tmp_path / "b", range(5000), chunk_bytes=16 * 1024)
    pending = w._mcap.pending_bytes
    assert 0 < pending < 16 * 1024 + 200
    shutil.copytree(tmp_path / "b", tmp_path / "killed")
    w.close()
    assert not (tmp_path / "killed" / "metadata.yaml").exists()
    info = bag_info(tmp_path / "killed")
    assert not info["complete"] and "agb bag recover" in info["status"]
    res = recover(tmp_path / "killed")
    assert res["changed"] and res["bytes_cut"] == 0
    full = read_bag(tmp_path / "b")["/a/displacement"]
    kept = read_bag(tmp_path / "killed")["/a/displacement"]
    steps = [m.step for _, m in kept]
    assert steps == list(range(len(steps)))
    # each step is 3 records of about 90 B: the pending chunk holds the rest
    assert len(full) - len(steps) <= pending // 150 + 1
    assert len(_mcap_messages(tmp_path / "killed")) == 2 * len(steps)
    info = bag_info(tmp_path / "killed")
    assert info["complete"] and info["recovered"] and info["lost_samples"] == 0
    assert recover(tmp_path / "killed")["changed"] is False        # complete now: left alone


def test_flush_interval_bounds_the_time_in_memory(tmp_path):
    now = [0.0]
    w = ChunkedMcapWriter(tmp_path / "x.mcap", chunk_bytes=1 << 20, flush_interval=0.25, clock=lambda: now[0])
    cid = w.add_channel(0, "/t", "cdr")
    w.write(cid, 1, b"\x00\x01\x00\x00abcd")
    assert w.pending_bytes > 0
    now[0] = 0.2
    w.flush_if_due()
    assert w.pending_bytes > 0
    now[0] = 0.26
    w.flush_if_due()                                  # the recorder's timer
    assert w.pending_bytes == 0
    w.write(cid, 2, b"\x00\x01\x00\x00abcd")
    now[0] = 0.6
    w.write(cid, 3, b"\x00\x01\x00\x00abcd")          # a write after the interval writes the chunk
    assert w.pending_bytes == 0
    w.close()


@pytest.mark.parametrize("cut", ["header", "mid", "late", "index", "summary"])
def test_recover_a_file_cut_anywhere(tmp_path, cut):
    w = _write(tmp_path / "b", range(4000), chunk_bytes=8 * 1024)
    w.close()
    (f,) = (tmp_path / "b").glob("*.mcap")
    data = f.read_bytes()
    size = len(data)
    first_chunk = data.index(b"\x06", 200)
    at = {"header": 12, "mid": size // 2, "late": int(size * 0.8), "summary": size - 100,
          "index": data.rindex(b"\x07", 0, size // 2) + 5}[cut]
    (tmp_path / "b" / "metadata.yaml").unlink()
    f.write_bytes(data[:at])
    if cut == "header":
        with pytest.raises(BagError, match="header"):
            recover(tmp_path / "b")
        return
    res = recover(tmp_path / "b")
    steps = [m.step for _, m in read_bag(tmp_path / "b")["/a/displacement"]]
    assert steps == list(range(len(steps)))
    assert len(steps) > (4000 * at) // size - 200 if at > first_chunk else True
    if cut == "summary":                  # only the summary was lost: every message is kept
        assert len(steps) == 4000 and res["messages"] == 2 * 4000
    assert len(_mcap_messages(tmp_path / "b")) >= 2 * len(steps)


def test_recover_refuses_what_it_cannot_mend(tmp_path):
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "e.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="0 bytes"):
        recover(tmp_path / "e")
    (tmp_path / "n").mkdir()
    with pytest.raises(BagError, match="one .mcap"):
        recover(tmp_path / "n")
    with pytest.raises(BagError, match="no metadata.yaml"):
        read_bag(tmp_path / "n")


def test_reading_needs_only_the_definitions_in_the_bag(tmp_path):
    """A type no installed package defines (a rig driver's own message) is
    decoded from the schema embedded in the bag; no ament index is needed."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg("uint64 step\nfloat64[3] probe\nstring note", "my_rig/msg/Probe"))
    (tmp_path / "r").mkdir()
    w = ChunkedMcapWriter(tmp_path / "r" / "r.mcap")
    sid = w.add_schema("my_rig/msg/Probe", "ros2msg", ts.generate_msgdef("my_rig/msg/Probe", ros_version=2)[0].encode())
    cid = w.add_channel(sid, "/rig/probe", "cdr")
    P = ts.types["my_rig/msg/Probe"]
    for k in range(10):
        w.write(cid, k, bytes(ts.serialize_cdr(P(step=k, probe=np.array([k, 2.0 * k, 0.5]), note="ok"),
                                               "my_rig/msg/Probe")))
    w.flush()
    w.abort()                                        # as if killed after a flush: recover mends it
    recover(tmp_path / "r")
    code = ("import sys; from agb_tools.bag import read_bag; "
            "m = read_bag(sys.argv[1])['/rig/probe']; print(sum(x.probe[1] for _, x in m))")
    env = dict(os.environ, AMENT_PREFIX_PATH=str(tmp_path / "no_ros"))
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "r")], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert float(r.stdout) == 90.0


def test_bag_reader_topics_and_order(tmp_path):
    _write(tmp_path / "b", range(100)).close()
    with BagReader(tmp_path / "b") as r:
        assert r.topics["/a/speed"] == SPEED and r.counts["/a/displacement"] == 100
        t = [t for _, t, _ in r.messages()]
        assert t == sorted(t)
        steps = [m.step for topic, _, m in r.decoded(["/a/speed"])]
    assert steps == list(range(100))


def test_playback_schedule(tmp_path):
    from agb_tools.bag_player import remapped, schedule
    _write(tmp_path / "b", range(50), force_steps={20}).close()
    with BagReader(tmp_path / "b") as r:
        ev = list(schedule(r, rate=2.0, clock_period=1e-3, remap={"/a": "/rig"}))
        data = [e for e in ev if e.raw is not None]
        clocks = [e for e in ev if e.raw is None]
        assert len(data) == 101 and {e.topic for e in data} == {"/rig/displacement", "/rig/speed",
                                                                "/rig/impact_force"}
        assert [e.due for e in data][-1] == pytest.approx(49 * 2e-4 / 2.0)
        # a tick before the messages it stamps, every 1 ms of bag time (5 steps)
        assert [c.t_ns for c in clocks] == [k * 200_000 for k in range(0, 50, 5)]
        assert all(ev[ev.index(c) + 1].t_ns == c.t_ns for c in clocks)
        ev = list(schedule(r, topics=["/a/speed"], rate=0, clock=False))
        assert len(ev) == 50 and all(e.due is None for e in ev)
        looped = schedule(r, topics=["/a/speed"], rate=1.0, loop=True, clock=False)
        two = [next(looped) for _ in range(100)]
        assert two[50].loop == 1 and two[50].t_ns == 0 and two[50].due > two[49].due
        with pytest.raises(BagError, match="no topic"):
            next(schedule(r, topics=["/nope"]))
        with pytest.raises(BagError, match="rate"):
            next(schedule(r, rate=-1.0))
    assert remapped("/agb/speed", {"/agb": "/x"}) == "/x/speed"
    assert remapped("/agbx/speed", {"/agb": "/x"}) == "/agbx/speed"
    assert remapped("/agb/speed", {"/agb": "/x", "/agb/speed": "/s"}) == "/s"


def test_bag_commands(tmp_path, capsys):
    from agb_tools.cli import main
    w = _write(tmp_path / "b", [k for k in range(500) if k != 7])
    shutil.copytree(tmp_path / "b", tmp_path / "k")
    w.close()
    assert main(["bag", "info", str(tmp_path / "b"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["complete"] and doc["lost_samples"] == 2 and doc["messages"] == 998
    assert main(["bag", "info", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "1 lost in 1 gaps" in out and "/a/speed" in out
    assert main(["bag", "info", str(tmp_path / "k")]) == 0
    assert "incomplete" in capsys.readouterr().out
    assert main(["bag", "recover", str(tmp_path / "k"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["changed"]
    assert main(["bag", "info", str(tmp_path / "k"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["complete"]
    assert main(["bag", "info", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a bag folder" in err


def _rosbags_messages(bag, topics=None):
    """(topic, t, raw) as rosbags' own reader gives them (BagReader's fallback path)."""
    with BagReader(bag) as r:
        conns = [c for c in r.connections if topics is None or c.topic in topics]
        return [(c.topic, t, bytes(raw)) for c, t, raw in r._r.messages(connections=conns)]


@pytest.mark.parametrize("times", ["in order", "ties and steps back", "chunks overlap in time"])
def test_bag_reader_reads_the_mcap_index_in_rosbags_order(tmp_path, times):
    """Issue 10: BagReader.messages reads a BagWriter bag from its MCAP chunk index itself
    (not through rosbags), giving the same (topic, time, bytes) sequence as rosbags' reader:
    a stable sort of the file by log time, also when a chunk steps back in time, when
    messages share a time stamp and when chunks overlap in time (the heap-merge path)."""
    ts = typestore()
    w = BagWriter(tmp_path / "b", {"/a/displacement": DISP, "/a/speed": SPEED}, chunk_bytes=2_000)
    rng = np.random.default_rng(3)
    for k in range(400):
        t = k * 200_000
        if times == "ties and steps back":
            t = 1_000_000 + (k // 3) * 200_000 - (400_000 if k % 17 == 5 else 0)
        elif times == "chunks overlap in time":
            t = int(rng.integers(0, 40)) * 1_000_000
        w.write("/a/speed", t, _raw(ts, SPEED, k, omega=300.0, angle=0.1 * k))
        w.write("/a/displacement", t, _raw(ts, DISP, k, x=1e-6 * k, y=-2e-6))
    w.close()
    with BagReader(tmp_path / "b") as r:
        got = [(topic, t, bytes(raw)) for topic, t, raw in r.messages()]
        one = [(topic, t, bytes(raw)) for topic, t, raw in r.messages(["/a/speed"])]
        assert r._index is not None and len(r._index.chunks) > 20           # the index path was taken
    assert got == _rosbags_messages(tmp_path / "b") and len(got) == 800
    assert one == _rosbags_messages(tmp_path / "b", {"/a/speed"}) and len(one) == 400


def test_bag_reader_falls_back_to_rosbags_without_an_index(tmp_path, monkeypatch):
    """A file whose summary the index reader does not take (here: a cut footer) is read by
    rosbags, with the same result."""
    from agb_tools import bag as bagmod
    _write(tmp_path / "b", range(50)).close()
    (f,) = (tmp_path / "b").glob("*.mcap")
    assert bagmod._McapIndex.open(f) is not None
    data = f.read_bytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(data[:-3] + b"xyz")                     # the magic after the footer spoilt
    assert bagmod._McapIndex.open(bad) is None
    monkeypatch.setattr(bagmod._McapIndex, "open", classmethod(lambda cls, path: None))
    with BagReader(tmp_path / "b") as r:
        got = [(topic, t, bytes(raw)) for topic, t, raw in r.messages()]
        assert r._index is None
    assert got == _rosbags_messages(tmp_path / "b") and len(got) == 100


OLD_SPEED_COMMAND = """std_msgs/Header header
float64 omega
float64 acceleration
LoopTag tag
"""
CMD = "agb_msgs/msg/SpeedCommand"


def test_speed_commands_with_and_without_start_time_read_back(tmp_path):
    """SpeedCommand gained start_time (issue 10): a bag of the new definition reads with
    the fast codec (start_time included); a bag written before, with its own definition
    without the field, still reads through that definition (the codec declines it)."""
    ts = typestore()
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    w = BagWriter(tmp_path / "new", {"/a/speed_command": CMD})
    msg = new_message(ts, CMD, header=H(stamp=T(sec=0, nanosec=52_400_000), frame_id=""), omega=1151.9,
                      acceleration=418.9, start_time=T(sec=1, nanosec=152_400_000))
    w.write("/a/speed_command", 1, bytes(ts.serialize_cdr(msg, CMD)))
    w.close()
    with BagReader(tmp_path / "new") as r:
        dec = r.raw_decoder("/a/speed_command")
        assert dec is not None
        (_, _, raw), = r.messages()
        assert dec(raw)[:7] == (0, 52_400_000, "", 1151.9, 418.9, 1, 152_400_000)
        m = r.deserialize(raw, CMD)
        assert (m.start_time.sec, m.start_time.nanosec) == (1, 152_400_000)

    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    old = get_typestore(Stores.ROS2_JAZZY)
    old.register(get_types_from_msg((typestore().generate_msgdef("agb_msgs/msg/LoopTag", ros_version=2)[0]),
                                    "agb_msgs/msg/LoopTag"))
    old.register(get_types_from_msg(OLD_SPEED_COMMAND, CMD))
    (tmp_path / "old").mkdir()
    mw = ChunkedMcapWriter(tmp_path / "old" / "old.mcap")
    sid = mw.add_schema(CMD, "ros2msg", old.generate_msgdef(CMD, ros_version=2)[0].encode())
    cid = mw.add_channel(sid, "/a/speed_command", "cdr")
    OT, OH = old.types["builtin_interfaces/msg/Time"], old.types["std_msgs/msg/Header"]
    om = new_message(old, CMD, header=OH(stamp=OT(sec=0, nanosec=7), frame_id=""), omega=104.7, acceleration=0.0)
    mw.write(cid, 1, bytes(old.serialize_cdr(om, CMD)))
    mw.flush()
    mw.abort()
    recover(tmp_path / "old")
    with BagReader(tmp_path / "old") as r:
        assert r.raw_decoder("/a/speed_command") is None          # not the codec's layout: decoded as defined
        (_, _, raw), = r.messages()
        m = r.deserialize(raw, CMD)
        assert m.omega == 104.7 and not hasattr(m, "start_time")

"""`agb runup --live`: a client speaking the Foxglove WebSocket protocol
connects to the run-up's server, sees the channels advertised (every topic the
packaged layout plots among them), subscribes, and receives the run-up:
the loop's CDR messages (decoded with their ros2msg definitions) and the
envelope rows, whose speed follows the profile."""
from __future__ import annotations

import json
import os
import socket
import struct
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

foxglove = pytest.importorskip("foxglove")          # the live extra (scripts/setup.sh installs it)
ws_client = pytest.importorskip("websockets.sync.client")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _layout_topics() -> set[str]:
    from agb_tools.live_view import LAYOUT
    doc = json.loads(LAYOUT.read_text())
    paths = []
    for cfg in doc["configById"].values():
        paths += [p["value"] for p in cfg.get("paths", [])]
        if "xAxisPath" in cfg:
            paths.append(cfg["xAxisPath"]["value"])
    return {p.split(".")[0] for p in paths}


def test_envelope_window_peaks():
    from agb_tools.live_view import EnvelopeWindow
    w = EnvelopeWindow(window=3, dt=1e-3)
    w.speed(100.0)
    w.command(1.0, -2.0)
    assert w.displacement(0, 3e-6, 4e-6) is None and w.displacement(1, 1e-6, 0.0) is None
    row = w.displacement(2, 0.0, -2e-6)
    assert row["peak_radial_um"] == pytest.approx(5.0) and row["peak_uy_v"] == 2.0
    assert row["rpm"] == pytest.approx(100.0 * 30 / 3.141592653589793) and row["t"] == pytest.approx(2e-3)
    assert w.displacement(3, 1e-6, 0.0) is None                     # a new window


def test_a_foxglove_client_receives_the_runup_live(tmp_path):
    from agb_tools.bag import typestore
    port = _free_port()
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(100 + os.getpid() % 100)))
    proc = subprocess.Popen([sys.executable, "-m", "agb_tools", "runup", "--modes", "off", "--from", "1000",
                             "--to", "3000", "--rate", "10000", "--set", "model=equivalent_2dof", "--namespace",
                             "/agb", "--live", "--live-port", str(port), "--live-wait", "120", "--json",
                             "--out", str(tmp_path)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 120
        ws = None
        while ws is None:
            try:
                ws = ws_client.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1",
                                       "foxglove.websocket.v1"], open_timeout=5)
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()[-3000:]
                time.sleep(0.2)
        ws.__enter__()           # used as a context manager (websockets >= 17 warns on bare use); closed below
        channels = {}
        while not {"/agb/live/envelope", "/agb/displacement"} <= set(channels):
            msg = ws.recv(timeout=60)
            if isinstance(msg, str):
                doc = json.loads(msg)
                if doc.get("op") == "advertise":
                    channels.update({c["topic"]: c for c in doc["channels"]})
        assert _layout_topics() <= set(channels)                    # the layout plots what is served
        assert channels["/agb/displacement"]["encoding"] == "cdr"
        assert channels["/agb/displacement"]["schemaEncoding"] == "ros2msg"
        subs = {1: "/agb/live/envelope", 2: "/agb/displacement"}
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()]}))
        got = {t: [] for t in subs.values()}
        ts = typestore()
        from websockets.exceptions import ConnectionClosed
        while True:                                                  # until the run ends and the server stops
            try:
                msg = ws.recv(timeout=120)
            except ConnectionClosed:
                break
            if isinstance(msg, bytes) and msg[0] == 1:              # message data
                sub, = struct.unpack_from("<I", msg, 1)
                payload = msg[1 + 4 + 8:]
                topic = subs[sub]
                got[topic].append(json.loads(payload) if topic.endswith("envelope") else
                                  ts.deserialize_cdr(payload, "agb_msgs/msg/DiscDisplacement"))
        ws.__exit__(None, None, None)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-3000:]
    env_rows = got["/agb/live/envelope"]
    assert len(env_rows) >= 10 and len(got["/agb/displacement"]) >= 100     # ~2,500 steps run
    rpm = [r["rpm"] for r in env_rows]
    assert all(b >= a - 1e-6 for a, b in zip(rpm, rpm[1:])) and rpm[-1] > rpm[0] and rpm[-1] <= 3000 + 1e-6   # follows the profile
    assert all(r["peak_radial_um"] > 0 for r in env_rows)
    steps = [m.step for m in got["/agb/displacement"]]
    assert steps == sorted(steps) and all(s % 10 == 9 for s in steps)   # every 10th sample (FORWARDED)
    live = json.loads(out)["modes"]["off"]["live"]
    assert live["sent"]["/agb/displacement"] >= len(steps) and live["sent"]["envelope"] >= len(env_rows)

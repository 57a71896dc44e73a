"""The run-up analysis streamed over a bag gives the whole-record functions'
numbers, in bounded memory, and `agb analyze --bag` prints and draws them."""
from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
import pytest

from agb_tools.analysis import RunupAccumulator, analyze_runup, envelope, runup_arrays, synchronous_amplitude, waterfall
from agb_tools.bag import BagWriter, new_message, typestore

DT = 2e-4


def _runup(n, w0=100.0, rate=400.0, fn=125.0, zeta=0.05, seed=0):
    """A run-up-like record: the 1X response of a 1-DOF rotor (resonance fn)
    to an unbalance, on a ramp of ``rate`` rad/s^2, plus a little noise."""
    t = np.arange(n) * DT
    omega = w0 + rate * t
    angle = np.mod(w0 * t + 0.5 * rate * t ** 2, 2 * math.pi)
    r = omega / (2 * math.pi * fn)
    h = r ** 2 / (1 - r ** 2 + 2j * zeta * r)
    z = 2e-6 * h * np.exp(1j * (w0 * t + 0.5 * rate * t ** 2))
    rng = np.random.default_rng(seed)
    x = z.real + rng.normal(0, 2e-8, n)
    y = z.imag + 0.3e-6 + rng.normal(0, 2e-8, n)
    return {"step": np.arange(n), "x": x, "y": y, "omega": omega, "angle": angle}


def test_streaming_equals_the_whole_record_functions():
    a = _runup(30_000)
    env, sync, wf = envelope(a), synchronous_amplitude(a), waterfall(a, DT, window=0.1)
    acc = RunupAccumulator(DT, wf_window=0.1, orbit_rpm=(2000.0, 3000.0))
    rng = np.random.default_rng(1)
    i = 0
    while i < a["x"].size:                       # blocks of any size
        j = min(a["x"].size, i + int(rng.integers(1, 3000)))
        acc.add(*(a[k][i:j] for k in ("step", "x", "y", "omega", "angle")))
        i = j
    res = acc.finish()
    np.testing.assert_array_equal(res["envelope"]["peak"], env["peak"])
    for k in sync:                               # windows held whole: the same arithmetic
        np.testing.assert_array_equal(res["sync"][k], sync[k])
    np.testing.assert_array_equal(res["waterfall"]["amp"], wf["amp"])
    np.testing.assert_allclose(res["waterfall"]["rpm"], wf["rpm"], rtol=1e-12)
    labels = [o["label"] for o in res["orbits"]]
    assert labels[:2] == ["2000 rpm", "3000 rpm"] and labels[2].startswith("largest peak")
    o = res["orbits"][0]                          # two revolutions from the crossing
    assert o["start_rpm"] == pytest.approx(2000, abs=1.0)      # 0.76 rpm per sample on this ramp
    assert o["x"].size == pytest.approx(2 / (o["rpm"] / 60) / DT, rel=0.01)
    # the 1X amplitude is the model's |h| at the speed (slow ramp: quasi-steady)
    r = res["sync"]["rpm"] / 60 / 125.0
    h = np.abs(2e-6 * r ** 2 / (1 - r ** 2 + 2j * 0.05 * r))
    np.testing.assert_allclose(res["sync"]["x_amp"], h, rtol=0.05)


def _bag(path, a):
    ts = typestore()
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    D, S = "agb_msgs/msg/DiscDisplacement", "agb_msgs/msg/RotorSpeed"
    with BagWriter(path, {"/rig/displacement": D, "/rig/speed": S}) as w:
        for k in range(a["x"].size):
            t = int(round(k * DT * 1e9))
            h = H(stamp=T(sec=t // 10 ** 9, nanosec=t % 10 ** 9), frame_id="disc")
            w.write("/rig/speed", t, bytes(ts.serialize_cdr(new_message(
                ts, S, header=h, step=k, omega=a["omega"][k], angle=a["angle"][k]), S)))
            w.write("/rig/displacement", t, bytes(ts.serialize_cdr(new_message(
                ts, D, header=h, step=k, x=a["x"][k], y=a["y"][k]), D)))


@pytest.mark.slow
def test_bag_analysis_equals_the_in_memory_one_and_memory_does_not_grow(tmp_path):
    """The streamed analysis of a bag equals the whole-record analysis of the
    same bag; its peak memory (tracemalloc) is the same for a 4x longer bag."""
    peaks = {}
    for n in (10_000, 40_000):
        a = _runup(n, rate=100.0)
        _bag(tmp_path / f"b{n}", a)
        tracemalloc.start()
        an = analyze_runup(tmp_path / f"b{n}")
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert an.samples == n and an.join_gaps == 0 and an.unmatched == 0 and an.dt == pytest.approx(DT)
    arr = runup_arrays(tmp_path / "b40000", "/rig")
    np.testing.assert_array_equal(an.envelope["peak"], envelope(arr)["peak"])
    np.testing.assert_array_equal(an.sync["x_amp"], synchronous_amplitude(arr)["x_amp"])
    np.testing.assert_array_equal(an.waterfall["amp"], waterfall(arr, DT, window=0.1)["amp"])
    assert an.max_radius == np.hypot(arr["x"], arr["y"]).max()
    # the whole-record path holds 40,000 x 5 values and every decoded message; the stream a block
    assert peaks[40_000] < 1.25 * peaks[10_000] + 1e6, peaks
    assert peaks[40_000] < 30e6, peaks


def test_gaps_are_counted_and_break_the_waterfall_segments():
    a = _runup(20_000)
    keep = np.ones(20_000, bool)
    keep[[500, 9_000, 9_001]] = False
    acc = RunupAccumulator(DT, wf_window=0.1)
    acc.add(*(a[k][keep] for k in ("step", "x", "y", "omega", "angle")))
    res = acc.finish()
    assert acc.gaps == 2
    # 500-sample segments restarted after each gap: runs of 500, 8,499 and 10,998 samples
    assert res["waterfall"]["amp"].shape[0] == 500 // 500 + 8_499 // 500 + 10_998 // 500


def test_agb_analyze_command(tmp_path, capsys):
    from agb_tools.cli import main
    a = _runup(40_000, w0=300.0, rate=300.0)
    _bag(tmp_path / "rig_runup", a)
    assert main(["analyze", "--bag", str(tmp_path / "rig_runup"), "--json", "--out", str(tmp_path / "o"),
                 "--orbit-rpm", "4000"]) == 0
    doc = json.loads(capsys.readouterr().out)
    an = analyze_runup(tmp_path / "rig_runup", orbit_rpm=(4000.0,))
    s = an.summary()
    for k in ("peak_radial_m", "peak_rpm", "sync_1x_peak_m", "waterfall_1x_energy_share"):
        assert doc[k] == s[k]
    assert doc["sync_1x_peak_rpm"] == pytest.approx(125 * 60, rel=0.03)   # the resonance
    assert doc["waterfall_1x_energy_share"] > 0.9
    for f in ("runup_envelope", "sync_1x", "waterfall", "orbits"):
        assert (tmp_path / "o" / f"{f}_rig_runup.png").stat().st_size > 10_000
    assert main(["analyze", "--bag", str(tmp_path / "nope")]) == 2
    assert "no such bag" in capsys.readouterr().err
    assert main(["analyze", "--bag", str(tmp_path / "rig_runup"), "--namespace", "/agb"]) == 2
    assert "namespace" in capsys.readouterr().err


@pytest.mark.ros
@pytest.mark.slow
def test_runup_bag_analysed_offline_gives_the_runs_numbers(tmp_path, capsys):
    """Issue 17's first Must show: `agb analyze --bag` on the bag `agb runup`
    made gives the run's envelope numbers; the largest radius over the bag
    equals the one the run-up node saw live on the topic, sample by sample."""
    import subprocess
    import sys

    from agb_tools.cli import main
    r = subprocess.run([sys.executable, "-m", "agb_tools", "runup", "--modes", "pid", "--from", "6000", "--to",
                        "7500", "--rate", "5000", "--json", "--out", str(tmp_path), "--namespace", "/ma"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["modes"]["pid"]
    assert main(["analyze", "--bag", run["bag"], "--json", "--out", str(tmp_path / "offline")]) == 0
    off = json.loads(capsys.readouterr().out)
    for k in ("peak_radial_m", "peak_rpm", "sync_1x_at_7000rpm_m", "waterfall_1x_energy_share"):
        assert off[k] == run[k], k
    assert off["samples"] == run["bag_samples"] and off["join_gaps"] == 0
    assert off["max_radius_m"] == run["live_max_radius_m"]

"""``agb runup --jobs N`` (issue 10: the main job on both cores): the modes' run-ups in
worker processes, each isolated (no discovery outside its process), give the same bags as
one after the other in this process, the summary in the order of ``--modes``; bad values
are one line. Nothing timed."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from agb_tools.bag import bag_info, read_bag

pytestmark = pytest.mark.ros

PROFILE = ["--from", "1000", "--to", "1500", "--rate", "5000"]
_ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")


def _runup(out, *extra):
    return subprocess.run([sys.executable, "-m", "agb_tools.cli", "runup", "--modes", "lqr,off,pid_retuned", *PROFILE,
                           "--out", str(out), "--json", *extra], capture_output=True, text=True, timeout=600,
                          env=_ENV)


def _loop(bag):
    rec = read_bag(bag, ["/agb/displacement", "/agb/valve_command", "/agb/valve_state"])
    return {t: [(m.step, m.x, m.y) if "displacement" in t else
                (m.step, m.ux, m.uy) if "command" in t else (m.step, tuple(m.effective_voltage)) for _, m in v]
            for t, v in rec.items()}


@pytest.mark.slow
def test_parallel_runups_record_the_same_bags_as_one_after_the_other(tmp_path):
    # three modes on two workers: one worker runs two run-ups one after the other (workers are
    # reused, forked after the warm-up of commands/runup.py's _warm)
    par, seq = _runup(tmp_path / "par", "--jobs", "2"), _runup(tmp_path / "seq")
    assert par.returncode == 0 and seq.returncode == 0, par.stderr[-2000:] + seq.stderr[-2000:]
    dp, ds = json.loads(par.stdout), json.loads(seq.stdout)
    assert list(dp["modes"]) == list(ds["modes"]) == ["lqr", "off", "pid_retuned"]   # the order of --modes
    for mode in ("lqr", "off", "pid_retuned"):
        bag = tmp_path / "par" / "bags" / f"runup_{mode}"
        info = bag_info(bag)
        assert info["complete"] and info["lost_samples"] == 0 and info["repeated_samples"] == 0, info["status"]
        assert dp["modes"][mode]["steps"] == ds["modes"][mode]["steps"] > 1000
        assert dp["modes"][mode]["peak_radial_m"] == ds["modes"][mode]["peak_radial_m"]
        assert dp["modes"][mode]["foreign_messages"] == 0
        assert _loop(bag) == _loop(tmp_path / "seq" / "bags" / f"runup_{mode}")
        for key in ("peak_rpm", "sync_1x_at_7000rpm_m", "waterfall_1x_energy_share", "command_on_rail_fraction",
                    "bag_samples"):
            assert dp["modes"][mode][key] == ds["modes"][mode][key], key
    assert (tmp_path / "par" / "runup_envelope.png").stat().st_size > 10_000


@pytest.mark.parametrize("extra, why", [(["--jobs", "0"], "--jobs must be a positive number or auto"),
                                        (["--jobs", "two"], "--jobs must be a positive number or auto"),
                                        (["--jobs", "2", "--network"], "not with --network or --live")])
def test_bad_jobs_is_one_line(tmp_path, extra, why):
    r = subprocess.run([sys.executable, "-m", "agb_tools.cli", "runup", "--modes", "off,pid", "--out",
                        str(tmp_path), *extra], capture_output=True, text=True, timeout=120, env=_ENV)
    assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("to_group", [True, False], ids=["ctrl-c to the process group", "sigint to agb only"])
def test_ctrl_c_stops_every_worker_and_leaves_complete_bags(tmp_path, to_group):
    """Ctrl-C during `agb runup --jobs 2` (three modes: a worker would take a second): the
    command stops with status 130 and one line, no mode is started after it, the bags of the
    run-ups that were running are closed and complete, and no worker is left behind (the
    workers are reused, so they must be let go, not only signalled)."""
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "agb_tools.cli", "runup", "--modes", "lqr,off,pid_retuned",
                             "--jobs", "2", "--quiet", "--out", str(tmp_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=_ENV, start_new_session=True)
    bags = tmp_path / "bags"
    deadline = time.monotonic() + 180
    # wait on the bags' size, not on the clock (a loaded machine may take seconds to start)
    while time.monotonic() < deadline and proc.poll() is None and \
            sum(f.stat().st_size for f in bags.glob("runup_*/*.mcap")) < 600_000:
        time.sleep(0.05)
    (os.killpg if to_group else os.kill)(proc.pid, signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted" in err and "Traceback" not in err, err[-2000:]
    started = sorted(p.name for p in bags.glob("runup_*"))
    assert started and "runup_pid_retuned" not in started, started          # not started after the stop
    for name in started:
        info = bag_info(bags / name)
        assert info["complete"] and info["lost_samples"] == 0, info["status"]


@pytest.mark.parametrize("block", [4096, 7])
def test_rail_fraction_read_as_columns_equals_message_by_message(tmp_path, monkeypatch, block):
    """The summary's 'commands on the rail' share: a block of valve commands read as numpy
    columns (commands/runup.py _command_columns) counts what the per-message decode counts
    (Python's max(|ux|, |uy|) >= limit, NaN included), whatever the block boundaries."""
    import math

    from agb_tools.bag import BagWriter, new_message, typestore
    from agb_tools.commands import runup as R
    ts = typestore()
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    cmd = "agb_msgs/msg/ValveCommand"
    w = BagWriter(tmp_path / "b", {"/agb/valve_command": cmd})
    values = [(0.0, 0.0), (5.0, 0.0), (0.0, -5.0), (4.999999999, 0.0), (-5.2, 1.0), (math.nan, 5.0),
              (5.0, math.nan), (math.nan, math.nan), (1.0, 2.0)] * 23
    for k, (ux, uy) in enumerate(values):
        h = H(stamp=T(sec=0, nanosec=k * 200_000), frame_id="disc")
        raw = bytes(ts.serialize_cdr(new_message(ts, cmd, header=h, step=k, ux=ux, uy=uy), cmd))
        w.write("/agb/valve_command", k * 200_000, raw)
    w.close()
    seen = []
    orig = R._command_columns

    def spy(*a):
        out = orig(*a)
        seen.append(out is not None)
        return out
    monkeypatch.setattr(R, "_command_columns", spy)
    columns = R._on_rail_fraction(tmp_path / "b", "/agb", 5.0, block=block)
    assert seen and all(seen)                                   # the column path was taken
    monkeypatch.setattr(R, "_command_columns", lambda *a: None)
    one_by_one = R._on_rail_fraction(tmp_path / "b", "/agb", 5.0, block=block)
    lim = 5.0 * (1 - 1e-9)
    expect = sum(max(abs(ux), abs(uy)) >= lim for ux, uy in values) / len(values)
    assert columns == one_by_one == expect

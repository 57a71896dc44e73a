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

"""`agb sweep`: parameter study of the rig (agb_tools/sweep.py, rig_study.py):
points of a spec, physics of the results, the Parquet table resumed after an
interruption, and the same results on a Dask LocalCluster and on a scheduler
with two workers started as separate processes."""
from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

pytest.importorskip("pyarrow")          # the sweep extra (scripts/setup.sh installs it)

from agb_tools.sweep import SweepError, load_spec, points_of, read_results, run_sweep

# two bearing groups (clearance) x two gains; the bearing linearised at two speeds only (cheap)
SPEC = """
name: t
settings: {speeds_rpm: [0.0, 12000.0], campbell_points: 13, gm_steps: 5}
grid:
  clearance: [2.2e-5, 2.6e-5]
  supply_pressure: [4.0e5]
  kp: [-5.0e4, -1.0e5]
"""


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "t.yaml"
    p.write_text(SPEC)
    return load_spec(p)


@pytest.fixture(scope="module")
def serial(spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run = run_sweep(spec, out, backend="serial", progress=None)
    return run, {r["key"]: r for r in read_results(run.folder).to_pylist()}


def test_points_of_a_grid_and_of_a_seeded_monte_carlo():
    pts = points_of({"grid": {"clearance": [1e-5, 2e-5, 3e-5], "kp": [-1e5, -2e5]}})
    assert len(pts) == 6 and {p["clearance"] for p in pts} == {1e-5, 2e-5, 3e-5}
    mc = {"monte_carlo": {"n": 50, "seed": 3, "uniform": {"clearance": [2e-5, 3e-5]}}}
    a, b = points_of(mc), points_of(mc)
    assert a == b and len(a) == 50 and all(2e-5 <= p["clearance"] <= 3e-5 for p in a)
    with pytest.raises(SweepError, match="unknown sweep parameter 'bogus'"):
        points_of({"grid": {"bogus": [1.0]}})
    with pytest.raises(SweepError, match="finite number"):
        points_of({"grid": {"clearance": ["a"]}})


def test_bad_spec_is_a_one_line_error(tmp_path):
    from agb_tools.cli import main
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: {clearance: [1e-5]}\nsettings: {bogus: 1}\n")
    r = subprocess.run([sys.executable, "-m", "agb_tools", "sweep", str(bad), "--serial"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "unknown settings ['bogus']" in r.stderr and r.stderr.count("\n") == 1
    assert main(["sweep", "no_such_spec"]) == 2


def test_a_stiffer_film_raises_the_critical_speed_and_the_pid_adds_damping(serial):
    """Physics the table must show: a smaller clearance stiffens the film
    (the film stiffness grows as the gap closes), so the first critical speed
    rises; the PID's derivative action damps the first two rotor-bearing
    modes beyond their open-loop damping; the upper gain margin found by
    bisection is a factor where the loop is still stable."""
    run, rows = serial
    assert run.complete and run.computed == 4 and not any(r["error"] for r in rows.values())
    by_c = {}
    for r in rows.values():
        by_c.setdefault(r["clearance"], r)
    assert by_c[2.2e-5]["crit1_rpm"] > by_c[2.6e-5]["crit1_rpm"]
    assert by_c[2.2e-5]["K_xx_design"] > by_c[2.6e-5]["K_xx_design"]
    for r in rows.values():
        assert 2000 < r["crit1_rpm"] < r["crit2_rpm"] < 12000
        assert r["cl_stable"] and r["cl_zeta1"] > r["ol_zeta1"] and r["cl_zeta2"] > r["ol_zeta2"]
        assert 1.0 < r["gm_up"] < 16.0


def test_an_interrupted_sweep_resumes_without_recomputing(spec, serial, tmp_path):
    _, ref = serial

    def ctrl_c_after_first_group(done, total, groups, ngroups, t0):
        raise KeyboardInterrupt          # as Ctrl-C once the first group is written

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, backend="serial", progress=ctrl_c_after_first_group)
    folder = tmp_path / "sweep_t"
    assert len(list((folder / "parts").glob("*.parquet"))) == 1 and not (folder / "results.parquet").exists()
    (folder / "parts" / "x.tmp").write_bytes(b"half a part")          # killed while writing one
    again = run_sweep(spec, tmp_path, backend="serial", progress=None)
    assert again.done_before == 2 and again.computed == 2 and again.complete
    rows = read_results(folder).to_pylist()
    assert sorted(r["key"] for r in rows) == sorted(ref)               # every point once
    for r in rows:
        assert r["crit1_rpm"] == pytest.approx(ref[r["key"]]["crit1_rpm"], rel=1e-12)
    third = run_sweep(spec, tmp_path, backend="serial", progress=None)
    assert third.computed == 0 and third.done_before == 4


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_same_results_on_a_local_cluster_and_on_a_scheduler_with_two_worker_processes(spec, serial, tmp_path):
    pytest.importorskip("distributed")
    _, ref = serial
    local = run_sweep(spec, tmp_path / "local", backend="local", workers=2, progress=None)
    assert local.complete and local.workers == 2
    port = _free_port()
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", addr,
                                           "--nthreads", "1", "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client
        with Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        from agb_tools.cli import main
        out = tmp_path / "remote"
        code = main(["sweep", str(spec.source), "--scheduler", addr, "--json", "--out", str(out), "--no-plot"])
        assert code == 0
        remote = {r["key"]: r for r in read_results(out / "sweep_t").to_pylist()}
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert len({r["worker_pid"] for r in remote.values()} - {os.getpid()}) >= 1
    for rows in (remote, {r["key"]: r for r in read_results(local.folder).to_pylist()}):
        assert sorted(rows) == sorted(ref)
        for k, r in rows.items():
            for c in ("crit1_rpm", "cl_zeta1", "gm_up"):
                assert r[c] == pytest.approx(ref[k][c], rel=1e-9)

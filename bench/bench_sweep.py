"""Benchmark: the 1,000-point parameter study (config/sweep_bearing_gains.yaml:
clearance x supply pressure x bias x kp x kd, 100 bearing solutions) in one
process, on a Dask LocalCluster of two single-threaded workers, and on a
scheduler with two worker processes started separately (as on a real
cluster), wall time against the one-process run measured here. Cluster
start-up is timed apart. BLAS threads pinned to 1 (every worker too).

    python bench/bench_sweep.py                 # the 1,000 points (several minutes)
    AGB_BENCH_SWEEP_GROUPS=10 python bench/bench_sweep.py   # the first 10 groups only
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchlib import Report  # noqa: E402


def main() -> None:
    from agb_tools.commands.sweep import _spec_path
    from agb_tools.rig_study import GAIN_NAMES
    from agb_tools.sweep import groups_of, load_spec, run_sweep

    spec = load_spec(_spec_path("sweep_bearing_gains"))
    ng = os.environ.get("AGB_BENCH_SWEEP_GROUPS")
    if ng:
        keep = list(groups_of(spec.points))[:int(ng)]
        spec.points = [p for p in spec.points
                       if next(iter(groups_of([p]))) in keep]
    n = len(spec.points)
    ngroups = len(groups_of(spec.points))
    rep = Report("sweep")
    rep.note(f"spec {spec.source}: {n} points in {ngroups} bearing groups "
             f"(gains {', '.join(g for g in GAIN_NAMES if g in spec.params)} vary within a group)")
    tmp = Path(tempfile.mkdtemp(prefix="agb_bench_sweep_"))

    t0 = time.perf_counter()
    c0 = time.process_time()
    one = run_sweep(spec, tmp / "serial", backend="serial", progress=None)
    serial = time.perf_counter() - t0
    rep.note(f"one process: {serial:.1f} s wall, {time.process_time() - c0:.1f} s CPU, "
             f"{serial / n * 1e3:.0f} ms a point")
    assert one.complete and one.computed == n

    from dask.distributed import Client, LocalCluster
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    startup = time.perf_counter() - t0
    t0 = time.perf_counter()
    loc = run_sweep(spec, tmp / "local", client=client, progress=None)
    local = time.perf_counter() - t0
    client.close()
    cluster.close()
    assert loc.complete and loc.computed == n
    rep.add(f"{n} points, LocalCluster 2 workers", local, floor=serial, floor_label="one process",
            ratio_label="x faster than one process", n=1, cluster_startup_s=startup)
    rep.note(f"LocalCluster start-up (not in the figure): {startup:.1f} s")

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", addr,
                                           "--nthreads", "1", "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=180)
        startup = time.perf_counter() - t0
        t0 = time.perf_counter()
        rem = run_sweep(spec, tmp / "remote", backend="scheduler", scheduler=addr, progress=None)
        remote = time.perf_counter() - t0
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert rem.complete and rem.computed == n
    rep.add(f"{n} points, scheduler + 2 worker processes", remote, floor=serial, floor_label="one process",
            ratio_label="x faster than one process", n=1, cluster_startup_s=startup)
    rep.note(f"scheduler + workers start-up (not in the figure): {startup:.1f} s")
    rep.note(f"machine: {os.cpu_count()} cores (shared: the ideal is 2x on 2 free cores)")
    rep.emit()


if __name__ == "__main__":
    main()

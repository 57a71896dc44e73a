"""Parameter studies of the rig (``agb sweep SPEC.yaml``): a grid or Monte
Carlo set of points, each evaluated by :mod:`agb_tools.rig_study` (critical
speeds, closed-loop damping, gain margins), on Dask distributed or in this
process, into one Parquet table that survives an interruption.

Spec (YAML)::

    name: clearance_pressure_gains      # results in OUT/sweep_<name>/
    settings:                           # rig_study.StudySettings (all optional)
      design_speed_rpm: 8000
      controller: pid_retuned
    grid:                               # full factorial (every combination)
      clearance: [2.0e-5, 2.5e-5, 3.0e-5]          # [m]  (bearing:bearing.clearance)
      supply_pressure: [3.0e5, 4.0e5, 5.0e5]       # [Pa] (bearing:injection.supply_pressure)
      bias_voltage: [4.0, 5.0]                     # [V]  (bearing:actuation.bias_voltage)
      kp: [-5.0e4, -1.0e5]                         # [V/m] both channels (ki, kd likewise)
    monte_carlo:                        # instead of (or besides) grid: random points
      n: 100
      seed: 1
      uniform: {clearance: [2.0e-5, 3.0e-5]}
      normal: {kd: [125.0, 10.0]}                  # mean, standard deviation

Any ``bearing:KEY`` / ``rotor:KEY`` of bearing.yaml / rotor.yaml can be swept.
Points that share their bearing and rotor parameters form a *group*: one
task, one bearing solution (the costly part), then each point's gains.

Results: ``OUT/sweep_<name>/parts/*.parquet``, one file per finished group,
written atomically (temporary name, then rename), so a sweep killed at any
moment keeps every finished group; a second run with the same spec reads the
parts, skips every point already there (keyed by a hash of its parameters,
the study settings and the calibration in force) and computes the rest.
At the end the parts are joined into ``OUT/sweep_<name>/results.parquet``
(one row per point: its parameters, its key, the results), and a figure.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Callable

import numpy as np

from agb_tools.rig_study import GAIN_NAMES, StudySettings, evaluate_group, split_overrides

__all__ = ["SweepSpec", "SweepError", "load_spec", "points_of", "run_sweep", "read_results"]


class SweepError(ValueError):
    """A bad spec or sweep option (one line)."""


@dataclass
class SweepSpec:
    name: str
    settings: StudySettings
    points: list[dict]
    source: str = ""
    params: list[str] = field(default_factory=list)


def _settings(d: dict, where: str) -> StudySettings:
    known = {f.name: f for f in fields(StudySettings)}
    bad = [k for k in d if k not in known]
    if bad:
        raise SweepError(f"{where}: unknown settings {bad}; known: {', '.join(known)}")
    vals = {}
    for k, v in d.items():
        default = getattr(StudySettings, k)
        if isinstance(default, tuple):
            if not isinstance(v, (list, tuple)):
                raise SweepError(f"{where}: settings.{k} must be a list")
            v = tuple(float(x) for x in v)
        elif isinstance(default, str):
            v = str(v)
        elif isinstance(default, int):
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise SweepError(f"{where}: settings.{k} must be a positive integer, got {v!r}")
        else:
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
                raise SweepError(f"{where}: settings.{k} must be a positive number, got {v!r}")
            v = float(v)
        vals[k] = v
    return StudySettings(**vals)


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SweepError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def points_of(doc: dict, where: str = "spec") -> list[dict]:
    """Points of a spec's ``grid`` (full factorial) and ``monte_carlo`` sections."""
    pts: list[dict] = []
    grid = doc.get("grid") or {}
    if not isinstance(grid, dict):
        raise SweepError(f"{where}: grid must map parameter names to lists of values")
    if grid:
        names = list(grid)
        axes = []
        for n in names:
            vals = grid[n] if isinstance(grid[n], list) else [grid[n]]
            if not vals:
                raise SweepError(f"{where}: grid.{n} has no values")
            axes.append([_number(v, f"{where}: grid.{n}") for v in vals])
        pts += [dict(zip(names, combo)) for combo in itertools.product(*axes)]
    mc = doc.get("monte_carlo")
    if mc:
        if not isinstance(mc, dict):
            raise SweepError(f"{where}: monte_carlo must be a mapping (n, seed, uniform, normal)")
        n = mc.get("n")
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SweepError(f"{where}: monte_carlo.n must be a positive integer, got {n!r}")
        rng = np.random.default_rng(mc.get("seed", 0))
        draws: dict[str, np.ndarray] = {}
        for kind in ("uniform", "normal"):
            for name, ab in (mc.get(kind) or {}).items():
                if not (isinstance(ab, list) and len(ab) == 2):
                    raise SweepError(f"{where}: monte_carlo.{kind}.{name} needs [a, b]")
                a, b = (_number(x, f"{where}: monte_carlo.{kind}.{name}") for x in ab)
                draws[name] = rng.uniform(a, b, n) if kind == "uniform" else rng.normal(a, b, n)
        if not draws:
            raise SweepError(f"{where}: monte_carlo has no uniform or normal parameters")
        pts += [{k: float(v[i]) for k, v in draws.items()} for i in range(n)]
    if not pts:
        raise SweepError(f"{where}: no points: give a grid or a monte_carlo section")
    for p in pts[:1]:
        try:
            split_overrides(p)
        except ValueError as exc:
            raise SweepError(f"{where}: {exc}") from None
    return pts


def load_spec(path: str | Path) -> SweepSpec:
    import yaml

    from agb_common.params import yaml_load as _yaml_load  # YAML with 1e5-style floats, as the parameter files
    path = Path(path)
    try:
        doc = _yaml_load(path.read_text())
    except OSError as exc:
        raise SweepError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise SweepError(f"{path}: malformed YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(doc, dict):
        raise SweepError(f"{path}: top level must be a mapping (name, settings, grid / monte_carlo)")
    bad = [k for k in doc if k not in ("name", "settings", "grid", "monte_carlo")]
    if bad:
        raise SweepError(f"{path}: unknown sections {bad}")
    name = str(doc.get("name") or path.stem)
    if not name.replace("_", "").replace("-", "").isalnum():
        raise SweepError(f"{path}: name {name!r} must be letters, digits, - and _")
    pts = points_of(doc, str(path))
    params = list(dict.fromkeys(k for p in pts for k in p))
    return SweepSpec(name, _settings(doc.get("settings") or {}, str(path)), pts, str(path), params)


# -- keys and groups ---------------------------------------------------------------
def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def context_digest(settings: StudySettings) -> str:
    """What every result depends on besides the point: study settings, calibration
    in force and the parameter files' contents."""
    from agb_common.params import load
    from agb_plant_sim.calibration import calibration_digest
    files = [load(n).digest() for n in ("agb_plant_sim:plant", "agb_plant_sim:rotor", "agb_plant_sim:bearing",
                                          "agb_controller:controller")]
    return _digest([asdict(settings), calibration_digest(), files])


def point_key(point: dict, ctx: str) -> str:
    return _digest([sorted(point.items()), ctx])


def groups_of(points: list[dict]) -> dict[str, tuple[dict, list[dict]]]:
    """{group id: (bearing/rotor parameters, points)} in first-seen order."""
    out: dict[str, tuple[dict, list[dict]]] = {}
    for p in points:
        shared = {k: v for k, v in p.items() if k not in GAIN_NAMES and k != "key"}
        gid = _digest(sorted(shared.items()))
        out.setdefault(gid, (shared, []))[1].append(p)
    return out


# -- the task a worker runs ----------------------------------------------------------
def run_group(shared: dict, points: list[dict], settings: StudySettings, calibration: str) -> list[dict]:
    """One group on a worker (any process: the calibration set travels with it)."""
    from agb_plant_sim.calibration import CALIBRATION_ENV
    os.environ[CALIBRATION_ENV] = calibration
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    rows = evaluate_group(shared, points, settings)
    pid = os.getpid()
    for r in rows:
        r["worker_pid"] = pid
    return rows


# -- results table ---------------------------------------------------------------------
def _parts(folder: Path) -> list[Path]:
    return sorted((folder / "parts").glob("*.parquet"))


def read_results(folder: str | Path):
    """All rows of a sweep folder (the parts, or results.parquet) as a pyarrow Table."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    folder = Path(folder)
    parts = _parts(folder)
    if parts:
        return pa.concat_tables([pq.read_table(p) for p in parts], promote_options="default")
    if (folder / "results.parquet").exists():
        return pq.read_table(folder / "results.parquet")
    return None


def _write_part(folder: Path, gid: str, rows: list[dict]) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq
    cols = list(dict.fromkeys(k for r in rows for k in r))
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    part = folder / "parts" / f"{gid}-{_digest([r['key'] for r in rows])[:8]}.parquet"
    tmp = part.with_suffix(".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, part)                 # atomic: a killed sweep never leaves half a part
    return part


@dataclass
class SweepRun:
    folder: Path
    total_points: int
    done_before: int
    computed: int
    groups_computed: int
    wall_time: float
    backend: str
    workers: int
    complete: bool
    results: Path | None = None


def _progress(done: int, total: int, groups: int, ngroups: int, t0: float) -> None:
    el = time.monotonic() - t0
    frac = done / total if total else 1.0
    eta = f", eta {el / max(groups, 1) * (ngroups - groups):.0f} s" if 0 < groups < ngroups else ""
    print(f"[{frac * 100:5.1f} %] {done}/{total} points ({groups}/{ngroups} groups this run), "
          f"{el:.1f} s{eta}", file=sys.stderr, flush=True)


def run_sweep(spec: SweepSpec, out: Path, *, backend: str = "local", workers: int = 2,
              scheduler: str | None = None, max_groups: int | None = None,
              progress: Callable | None = _progress, client=None) -> SweepRun:
    """Evaluate every point of ``spec`` not yet in ``out/sweep_<name>/`` (module doc).

    ``backend``: ``local`` (a Dask LocalCluster of ``workers`` single-threaded
    worker processes), ``scheduler`` (an existing Dask scheduler at
    ``scheduler``), ``serial`` (this process, no Dask). ``client``: an existing
    ``dask.distributed.Client`` to use instead. ``max_groups``: compute at most
    that many groups in this run (the rest in a later one)."""
    from agb_plant_sim.calibration import active_calibration
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise SweepError("the results table needs pyarrow: pip install pyarrow (or agb[sweep])") from None
    folder = Path(out) / f"sweep_{spec.name}"
    (folder / "parts").mkdir(parents=True, exist_ok=True)
    for tmp in (folder / "parts").glob("*.tmp"):
        tmp.unlink()                                   # a part being written when the sweep was killed
    ctx = context_digest(spec.settings)
    cal = active_calibration()
    keyed = []
    for p in spec.points:
        keyed.append({**p, "key": point_key(p, ctx)})
    done_keys = set()
    prev = read_results(folder)
    if prev is not None and "key" in prev.column_names:
        done_keys = set(prev.column("key").to_pylist())
    todo = [p for p in keyed if p["key"] not in done_keys]
    done_before = len(keyed) - len(todo)
    tasks = [(gid, shared, pts) for gid, (shared, pts) in groups_of(todo).items()]
    if max_groups is not None:
        tasks = tasks[:max_groups]
    t0 = time.monotonic()
    done, ngroups, computed = done_before, len(tasks), 0
    if progress and done_before:
        print(f"resuming {folder}: {done_before} of {len(keyed)} points done, {len(todo)} to compute",
              file=sys.stderr, flush=True)

    def finish(gid, pts, rows):
        nonlocal done, computed
        full = []
        for p, r in zip(pts, rows):
            row = {k: v for k, v in p.items()}
            row.update(r)
            full.append(row)
        _write_part(folder, gid, full)
        done += len(full)
        computed += len(full)

    nworkers = 1
    finished = 0
    if not tasks:
        pass                                           # all done: no cluster to start
    elif backend == "serial" and client is None:
        for gid, shared, pts in tasks:
            rows = run_group(shared, [_strip(p) for p in pts], spec.settings, cal)
            finish(gid, pts, rows)
            finished += 1
            if progress:
                progress(done, len(keyed), finished, ngroups, t0)
    else:
        own = None
        if client is None:
            try:
                from dask.distributed import Client, LocalCluster
            except ImportError:
                raise SweepError("Dask is not installed: pip install 'dask[distributed]' (or agb[sweep]), "
                                 "or use --serial") from None
            if backend == "scheduler":
                if not scheduler:
                    raise SweepError("--scheduler needs an address, e.g. tcp://127.0.0.1:8786")
                try:
                    own = client = Client(scheduler, timeout=20)
                except OSError as exc:
                    raise SweepError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                own = client = Client(cluster)
        try:
            from dask.distributed import as_completed
            nworkers = max(1, len(client.scheduler_info().get("workers", {})))
            futs = {}
            for gid, shared, pts in tasks:
                f = client.submit(run_group, shared, [_strip(p) for p in pts], spec.settings, cal,
                                  key=f"agb-sweep-{spec.name}-{gid}", pure=False)
                futs[f] = (gid, pts)
            for f in as_completed(futs):
                gid, pts = futs[f]
                finish(gid, pts, f.result())
                finished += 1
                if progress:
                    progress(done, len(keyed), finished, ngroups, t0)
        finally:
            if own is not None:
                own_cluster = getattr(own, "cluster", None)
                own.close()
                if own_cluster is not None and backend != "scheduler":
                    own_cluster.close()
    wall = time.monotonic() - t0
    complete = done == len(keyed)
    res = None
    if complete:
        import pyarrow.parquet as pq
        table = read_results(folder)
        order = {p["key"]: i for i, p in enumerate(keyed)}
        idx = sorted(range(table.num_rows), key=lambda i: order.get(table.column("key")[i].as_py(), 1 << 60))
        res = folder / "results.parquet"
        tmp = res.with_suffix(".tmp")
        pq.write_table(table.take(idx), tmp)
        os.replace(tmp, res)
    return SweepRun(folder, len(keyed), done_before, computed, finished, wall,
                    "serial" if backend == "serial" and client is None else backend, nworkers, complete, res)


def _strip(p: dict) -> dict:
    return {k: v for k, v in p.items() if k != "key"}


def sweep_figure(table, params: list[str], path: Path) -> str | None:
    """Critical speed, least closed-loop damping and upper gain margin against
    the first swept parameter, coloured by the second."""
    from agb_tools.figures import save_figure
    from agb_tools.plotting import pyplot
    plt = pyplot()
    cols = table.column_names
    if not params or params[0] not in cols:
        return None
    x = np.array(table.column(params[0]).to_pylist(), float)
    c = np.array(table.column(params[1]).to_pylist(), float) if len(params) > 1 else None
    panels = [(k, lbl) for k, lbl in (("crit1_rpm", "1st critical speed [rpm]"),
                                      ("cl_zeta1", "closed-loop damping ratio, 1st mode [-]"),
                                      ("gm_up", "upper gain margin [x]")) if k in cols]
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4), squeeze=False)
    for ax, (k, lbl) in zip(axes[0], panels):
        y = np.array([np.nan if v is None else v for v in table.column(k).to_pylist()], float)
        y[~np.isfinite(y)] = np.nan
        sc = ax.scatter(x, y, c=c, s=12, cmap="viridis")
        ax.set_xlabel(params[0])
        ax.set_ylabel(lbl)
        ax.grid(True, alpha=0.3)
    if c is not None:
        fig.colorbar(sc, ax=axes[0, -1], label=params[1])
    fig.suptitle(f"agb sweep: {table.num_rows} points")
    return save_figure(fig, path)

"""``agb sweep SPEC``: a parameter study of the rig on Dask (agb_tools/sweep.py)."""
from __future__ import annotations

import math
from pathlib import Path

from agb_tools.cli import Result, UserError


def register(sub, common):
    p = sub.add_parser("sweep", parents=[common],
                       help="parameter study (grid / Monte Carlo): critical speeds, closed-loop damping and "
                            "gain margins, on Dask; resumable Parquet table")
    p.add_argument("spec", help="sweep spec YAML: a path, or a packaged name (e.g. sweep_bearing_gains)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=2,
                   help="worker processes of the LocalCluster started for the sweep (default 2)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    g.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--max-groups", type=int, default=None,
                   help="compute at most this many bearing groups in this run (the rest on the next)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.set_defaults(func=run)


def _spec_path(name: str) -> Path:
    path = Path(name)
    if path.exists():
        return path
    here = Path(__file__).resolve().parents[1] / "config"
    cand = here / (name if name.endswith(".yaml") else f"{name}.yaml")
    if cand.exists():
        return cand
    have = ", ".join(sorted(p.stem for p in here.glob("sweep_*.yaml")))
    raise UserError(f"sweep spec {name!r}: no such file, nor a packaged spec ({have})")


def run(args) -> Result:
    import numpy as np

    from agb_tools.sweep import SweepError, _progress, load_spec, read_results, run_sweep, sweep_figure
    if args.overrides:
        raise UserError("agb sweep takes its parameters from the spec (grid / monte_carlo), not --set")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be >= 1, got {args.workers}")
    if args.max_groups is not None and args.max_groups < 0:
        raise UserError(f"--max-groups must be >= 0, got {args.max_groups}")
    try:
        spec = load_spec(_spec_path(args.spec))
        backend = "serial" if args.serial else ("scheduler" if args.scheduler else "local")
        run = run_sweep(spec, args.out, backend=backend, workers=args.workers, scheduler=args.scheduler,
                        max_groups=args.max_groups, progress=None if args.quiet or args.json else _progress)
    except SweepError as exc:
        raise UserError(str(exc)) from None
    table = read_results(run.folder)
    data = {"spec": spec.source, "name": spec.name, "points": run.total_points, "done_before": run.done_before,
            "computed": run.computed, "groups_computed": run.groups_computed, "wall_time_s": run.wall_time,
            "backend": run.backend, "workers": run.workers, "complete": run.complete,
            "results": str(run.results) if run.results else None, "folder": str(run.folder),
            "parameters": spec.params}
    lines = [f"sweep {spec.name}: {run.total_points} points, {run.done_before} done before, {run.computed} "
             f"computed in {run.wall_time:.1f} s ({run.backend}, {run.workers} worker(s))"]
    figs = []
    if table is not None and table.num_rows:
        def col(k):
            return np.array([math.nan if v is None else float(v) for v in table.column(k).to_pylist()]) \
                if k in table.column_names else np.array([])
        summ: dict[str, object] = {}
        for k in ("crit1_rpm", "crit2_rpm", "ol_zeta1", "cl_zeta1", "cl_zeta2", "gm_up"):
            v = col(k)
            v = v[np.isfinite(v)]
            if v.size:
                summ[k] = {"min": float(v.min()), "max": float(v.max()), "median": float(np.median(v))}
                lines.append(f"  {k:>10}: {v.min():10.4g} .. {v.max():10.4g} (median {np.median(v):.4g})")
        st = col("cl_stable")
        if st.size:
            summ["stable_fraction"] = float(np.nanmean(st))
            lines.append(f"  closed loop stable at {np.nanmean(st) * 100:.0f} % of the points")
        errors = sum(1 for e in table.column("error").to_pylist() if e) if "error" in table.column_names else 0
        summ["errors"] = errors
        if errors:
            lines.append(f"  {errors} point(s) without a result (no bearing equilibrium, ...): see the error column")
        data["summary"] = summ
        if run.complete and not args.no_plot:
            f = sweep_figure(table, spec.params, args.out / f"sweep_{spec.name}.png")
            if f:
                figs.append(f)
    if run.results:
        lines.append(f"results: {run.results}")
    else:
        lines.append(f"incomplete: {run.total_points - run.done_before - run.computed} points left; "
                     f"run the same command again to resume")
    return Result(data, "\n".join(lines), figs)

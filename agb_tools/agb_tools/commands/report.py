"""``agb report``: one self-contained HTML page of a run (agb_tools/report.py).

By default it reports what ``--out`` holds: every run-up bag ``bags/runup_*``
(as `agb runup` leaves them), every sweep ``sweep_*/results.parquet`` and the
validation scoreboard ``validate.md``; ``--bag`` / ``--sweep`` name others.
Writes ``--out/report.html`` (figures embedded, every number with its source).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from agb_tools.cli import Result, UserError

RPM_1X = 7000.0


def register(sub, common):
    p = sub.add_parser("report", parents=[common], help="one self-contained HTML report of a run (figures, numbers, sources)")
    p.add_argument("--bag", type=Path, action="append", default=[], help="run-up bag folder (repeatable; default "
                   "OUT/bags/runup_*)")
    p.add_argument("--sweep", type=Path, action="append", default=[],
                   help="sweep folder with results.parquet (repeatable; default OUT/sweep_*)")
    p.add_argument("--title", default="agb: run report", help="page title")
    p.add_argument("--file", default="report.html", help="file name in --out (default report.html)")
    p.set_defaults(func=run)


def _bag_section(bag: Path, out: Path, limit: float, overrides):
    from agb_tools.bag import BagError, bag_info
    from agb_tools.commands import analyze
    from agb_tools.report import Section
    name = bag.resolve().name
    s = Section(f"Run-up bag {name}")
    try:
        info = bag_info(bag)
    except (BagError, OSError) as exc:
        raise UserError(f"--bag {bag}: {exc}") from None
    src_info = f"{bag}/metadata.yaml + MCAP summary (agb bag info)"
    s.add("bag complete", bool(info.get("complete")), "", src_info)
    s.add("status", info.get("status", ""), "", src_info)
    s.add("messages", info.get("messages"), "", src_info)
    s.add("duration (simulated)", info.get("duration_s"), "s", src_info)
    s.add("samples lost (step gaps)", info.get("lost_samples"), "", f"{bag}: step sequence of every topic (agb bag info)")
    for t in info.get("topics", []):
        s.add(f"{t['topic']} messages", t["count"], t.get("type", ""), src_info)
    ns = argparse.Namespace(bag=bag, namespace=None, revs=4, window=0.1, fmax=600.0,
                            orbit_rpm="2000,4000,6000,8000,10000", limit=limit, dt=None, no_plot=False,
                            quiet=True, json=True, out=out / "report_figures", overrides=overrides)
    res = analyze.run(ns)
    d = res.data
    src = f"{bag}: displacement + speed, agb analyze (4-revolution windows, analysis.py)"
    s.add("samples analysed", d["samples"], "", src)
    s.add("peak radial disc displacement", None if d["peak_radial_m"] is None else d["peak_radial_m"] * 1e6, "µm", src)
    s.add("at speed", d["peak_rpm"], "rpm", src)
    s.add("displacement limit", limit * 1e6, "µm", "J4 Fig. 9 (plant.yaml limits.displacement)")
    if d["peak_radial_m"] is not None:
        s.add("peak below the limit", d["peak_radial_m"] < limit, "", "peak vs limit above")
    s.add("1X peak", None if d.get("sync_1x_peak_m") is None else d["sync_1x_peak_m"] * 1e6, "µm", src)
    s.add("1X peak at", d.get("sync_1x_peak_rpm"), "rpm", src)
    at = d.get(f"sync_1x_at_{RPM_1X:.0f}rpm_m")
    s.add(f"1X amplitude at {RPM_1X:.0f} rpm", None if at is None else at * 1e6, "µm",
          src + "; J4 compares 1X at 7,000 rpm with and without control")
    s.add("share of waterfall energy at 1X", d.get("waterfall_1x_energy_share"), "", src + " (Hann main lobe)")
    captions = {"runup_envelope": "Envelope: peak radial displacement and 1X amplitude against speed (cf. J4 Fig. 9)",
                "sync_1x": "1X amplitude and phase against speed", "waterfall": "Waterfall of the vertical "
                "displacement (cf. thesis Figs. 4.7-4.8)", "orbits": "Disc orbits at selected speeds"}
    for f in res.figures:
        stem = Path(f).stem
        key = next((k for k in captions if stem.startswith(k)), stem)
        s.figures.append((f, f"{captions.get(key, stem)} — bag {name}"))
    return s


def _sweep_section(folder: Path, out: Path):
    import numpy as np

    from agb_tools.report import Section
    from agb_tools.sweep import read_results, sweep_figure
    table = read_results(folder)
    if table is None:
        raise UserError(f"--sweep {folder}: no results (parts/*.parquet or results.parquet)")
    s = Section(f"Sweep {folder.name}")
    src = f"{folder}/results.parquet (agb sweep, rig_study.py)"
    s.add("points", table.num_rows, "", src)
    skip = {"key", "error", "worker_pid", "seconds", "bearing_seconds"}
    results = ("eccentricity_design", "K_xx_design", "ol_zeta1", "ol_fn1_hz", "ol_zeta2", "ol_fn2_hz", "crit1_rpm",
               "crit1_zeta", "crit2_rpm", "crit2_zeta", "cl_stable", "cl_max_growth", "cl_zeta1", "cl_fn1_hz",
               "cl_zeta2", "cl_fn2_hz", "gm_up", "gm_down")
    params = [c for c in table.column_names if c not in skip and c not in results]
    units = {"crit1_rpm": "rpm", "crit2_rpm": "rpm", "ol_fn1_hz": "Hz", "ol_fn2_hz": "Hz", "cl_fn1_hz": "Hz",
             "cl_fn2_hz": "Hz", "K_xx_design": "N/m", "cl_max_growth": "1/s", "gm_up": "x", "gm_down": "x",
             "clearance": "m", "supply_pressure": "Pa", "bias_voltage": "V", "kp": "V/m", "ki": "V/(m s)",
             "kd": "V s/m"}
    for c in params:
        v = np.array([x for x in table.column(c).to_pylist() if isinstance(x, (int, float))], float)
        if v.size:
            s.add(f"{c} (swept): min .. max", f"{v.min():.4g} .. {v.max():.4g}", units.get(c, ""), src)
    for c in results:
        if c not in table.column_names:
            continue
        v = np.array([np.nan if x is None else float(x) for x in table.column(c).to_pylist()], float)
        v = v[np.isfinite(v)]
        if v.size:
            s.add(f"{c}: min / median / max", f"{v.min():.4g} / {np.median(v):.4g} / {v.max():.4g}",
                  units.get(c, ""), src)
    fig = sweep_figure(table, params, out / "report_figures" / f"{folder.name}.png")
    if fig:
        s.figures.append((fig, f"Sweep {folder.name}: results against {params[0] if params else ''}"))
    return s


def run(args) -> Result:
    from agb_common.params import load
    from agb_tools.report import Section, render
    out: Path = args.out
    bags = list(args.bag) or sorted(p for p in (out / "bags").glob("runup_*") if p.is_dir())
    sweeps = list(args.sweep) or sorted(p for p in out.glob("sweep_*") if p.is_dir())
    validate = out / "validate.md"
    if not bags and not sweeps and not validate.exists():
        raise UserError(f"nothing to report in {out}: no bags/runup_*, sweep_*/ or validate.md "
                        "(run `agb runup` / `agb sweep` first, or give --bag / --sweep)")
    for b in bags:
        if not b.is_dir():
            raise UserError(f"--bag {b}: not a bag folder")
    limit = load("agb_plant_sim:plant", args.overrides).float("limits.displacement", positive=True)
    sections = [_bag_section(b, out, limit, args.overrides) for b in bags]
    sections += [_sweep_section(Path(s), out) for s in sweeps]
    if validate.exists():
        sections.append(Section("Validation scoreboard", text=f"{validate} (agb validate)", pre=validate.read_text()))
    page = render(args.title, sections, subtitle=f"Output folder {out.resolve()}.")
    path = out / args.file
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    nfig = sum(len(s.figures) for s in sections)
    nnum = sum(len(s.rows) for s in sections)
    return Result({"report": str(path), "sections": [s.title for s in sections], "figures": nfig, "numbers": nnum,
                   "bytes": len(page.encode())},
                  f"report {path}: {len(sections)} sections, {nfig} figures, {nnum} numbers with their sources "
                  f"({len(page.encode()) / 1e6:.1f} MB, self-contained)")


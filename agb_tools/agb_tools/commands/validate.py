"""``agb validate``: the thesis scoreboard of the rig model (issue 8).

``agb validate [--calibrations fitted,nominal] [--refresh]`` evaluates every
row of agb_tools/validation/targets.py for each calibration set (columns side
by side), prints the table (or ``--json``: a ``targets`` list per set, each
with a boolean ``pass``), and writes ``validate.md`` and PNG figures to
``--out``. Results are cached in the bearing-table cache folder, keyed on a
hash of every parameter file and the model source (a second run takes
seconds). ``agb validate calibrate`` runs the joint fit on the training rows
(agb_tools/validation/calibrate.py, ``--model`` picks the parameter set) and
writes the result (parameters, intervals, correlations, residuals, overrides)
to ``--out/calibration_<model>.json``.
"""
from __future__ import annotations

import argparse
import time

from agb_tools.cli import Result, SubParsers, UserError


def register(sub: SubParsers, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("validate", parents=[common], help="thesis scoreboard of the rig model (issue 8)")
    p.add_argument("action", nargs="?", default="scoreboard", choices=("scoreboard", "calibrate"))
    p.add_argument("--calibrations", default=None,
                   help="comma-separated calibration sets to compare (default: the active one and 'nominal')")
    p.add_argument("--refresh", action="store_true", help="recompute, ignoring the cache")
    p.add_argument("--model", default="valve_housing",
                   help="calibrate: parameter set (valve_housing, valve_rigid, housing; calibrate.MODELS)")
    p.add_argument("--no-figures", action="store_true", help="skip the Markdown report and PNGs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> Result:
    from agb_plant_sim.calibration import active_calibration, calibration_doc
    if args.overrides:
        raise UserError("agb validate takes only --set calibration=NAME (the scoreboard is of the parameter files)")
    if args.action == "calibrate":
        from agb_tools.validation.calibrate import MODELS, calibrate
        if args.model not in MODELS:
            raise UserError(f"unknown calibration model {args.model!r} (have {', '.join(MODELS)})")
        res = calibrate(args.out, args.model)
        return Result(res, res["text"])
    from agb_tools.validation import scoreboard as sb
    sets = calibration_doc()["sets"]
    names = [s.strip() for s in args.calibrations.split(",")] if args.calibrations else \
        list(dict.fromkeys([active_calibration(), "nominal"]))
    for n in names:
        if n not in sets:
            raise UserError(f"unknown calibration set {n!r} (have {', '.join(sorted(sets))})")
    t0 = time.perf_counter()
    docs, cols = {}, {}
    for n in names:
        docs[n] = sb.evaluate(n, refresh=args.refresh, progress=not args.json)
        cols[n] = sb.rows(docs[n])
    figures = []
    if not args.no_figures:
        from agb_tools.validation.figures import validation_figures
        figures = validation_figures(docs, cols, args.out)
        figures.append(sb.report_markdown(cols, docs, figures, args.out / "validate.md"))
    elapsed = time.perf_counter() - t0
    data = {"calibrations": {n: {"summary": sb.summary(cols[n]), "targets": cols[n],
                                 "from_cache": docs[n]["from_cache"], "compute_seconds": docs[n]["seconds"],
                                 "study_seconds": docs[n].get("study_seconds")}
                             for n in names},
            "targets": cols[names[0]], "seconds": elapsed}
    text = sb.report_text(cols) + f"\n({elapsed:.1f} s; " + ", ".join(
        f"{n}: {'cache' if docs[n]['from_cache'] else f'computed in {docs[n][chr(115) + 'econds']:.0f} s'}"
        for n in names) + ")"
    return Result(data, text, figures)

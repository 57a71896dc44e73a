"""``agb analyze --bag PATH``: run-up analysis of any recorded bag, offline.

Envelope (peak radial disc displacement per 4 revolutions), 1X amplitude and
phase against speed, orbits and the waterfall, streamed over the bag with
bounded memory (:func:`agb_tools.analysis.analyze_runup`, the same code
`agb runup` runs after each run). Reads ``DiscDisplacement`` and
``RotorSpeed`` of one namespace (``--namespace`` if the bag has several);
the types are read from the bag, so no agb_msgs build is needed.

Figures (in ``--out``): ``runup_envelope_<name>.png`` (as `agb runup`'s
``runup_envelope.png``), ``waterfall_<name>.png``, ``sync_1x_<name>.png``
(1X amplitude and phase), ``orbits_<name>.png``; ``<name>`` is the bag's
folder name.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from agb_tools.cli import Result, UserError


def register(sub: Any, common: Any) -> None:
    p = sub.add_parser("analyze", parents=[common],
                       help="envelope, 1X, orbits and waterfall of a recorded run-up bag")
    p.add_argument("--bag", type=Path, required=True, help="run-up bag folder")
    p.add_argument("--namespace", default=None, help="namespace of the topics (default: the bag's only one)")
    p.add_argument("--revs", type=int, default=4, help="revolutions per envelope / 1X window (default 4)")
    p.add_argument("--window", type=float, default=0.1, help="[s] waterfall segment (default 0.1)")
    p.add_argument("--fmax", type=float, default=600.0, help="[Hz] waterfall top frequency (default 600)")
    p.add_argument("--orbit-rpm", default="2000,4000,6000,8000,10000",
                   help="speeds [rpm] whose first crossing gets an orbit plot (default 2000,...,10000)")
    p.add_argument("--limit", type=float, default=None,
                   help="[m] displacement limit drawn on the figures (default: limits.displacement of plant.yaml)")
    p.add_argument("--dt", type=float, default=None, help="[s] sample time (default: from the header stamps)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNGs")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def _speeds(text: str) -> list[float]:
    try:
        v = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--orbit-rpm: expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(x) and x >= 0 for x in v):
        raise UserError(f"--orbit-rpm: expected non-negative speeds, got {text!r}")
    return v


def run(args: Any) -> Result:
    from agb_common.params import load
    from agb_tools.analysis import analyze_runup
    from agb_tools.bag import BagError
    from agb_tools.figures import orbits_figure, runup_envelope_figure, sync_1x_figure, waterfall_figure

    for name, v, lo in (("--window", args.window, 0.0), ("--fmax", args.fmax, 0.0)):
        if not (math.isfinite(v) and v > lo):
            raise UserError(f"{name} must be a positive number, got {v}")
    if args.revs < 1:
        raise UserError(f"--revs must be >= 1, got {args.revs}")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        raise UserError(f"--dt must be a positive number of seconds, got {args.dt}")
    limit = args.limit if args.limit is not None else load("agb_plant_sim:plant", args.overrides).float(
        "limits.displacement", positive=True)
    show = not (args.quiet or args.json)

    def progress(frac: float) -> None:
        if show:
            print(f"[{frac * 100:5.1f} %] reading {args.bag}", file=sys.stderr, flush=True)
    try:
        an = analyze_runup(args.bag, namespace=args.namespace, revs=args.revs, dt=args.dt,
                           wf_window=args.window, fmax=args.fmax, orbit_rpm=_speeds(args.orbit_rpm),
                           block=50_000, progress=progress)
    except BagError as exc:
        raise UserError(str(exc)) from None
    s = an.summary()
    name = Path(args.bag).resolve().name
    figs = []
    if not args.no_plot and an.envelope["rpm"].size:
        figs.append(runup_envelope_figure({name: {"envelope": an.envelope, "sync": an.sync}}, limit,
                                          args.out / f"runup_envelope_{name}.png", f"Run-up, bag {name}"))
        figs.append(sync_1x_figure(an.sync, args.out / f"sync_1x_{name}.png", f"1X response, bag {name}"))
        if an.waterfall is not None:
            figs.append(waterfall_figure(an.waterfall, args.out / f"waterfall_{name}.png",
                                         f"Waterfall, vertical disc displacement, bag {name}"))
        if an.orbits:
            figs.append(orbits_figure(an.orbits, args.out / f"orbits_{name}.png", limit, f"Disc orbits, bag {name}"))
    data = {**s, "limit_m": limit,
            "envelope": an.envelope, "sync": an.sync,
            "orbits": [{"label": o["label"], "rpm": o["rpm"], "samples": int(o["x"].size),
                        "max_radius_m": float((o["x"] ** 2 + o["y"] ** 2).max() ** 0.5)} for o in an.orbits]}
    lines = [f"bag {args.bag}: {an.samples} samples (steps {an.first_step}..{an.last_step}, "
             f"{an.join_gaps} gaps, {an.unmatched} unmatched), Ts {an.dt * 1e3:g} ms, namespace {an.namespace}"]
    if s["peak_radial_m"] is not None:
        at7k = s["sync_1x_at_7000rpm_m"]
        lines.append(f"peak radial displacement {s['peak_radial_m'] * 1e6:.2f} um at {s['peak_rpm']:.0f} rpm "
                     f"(limit {limit * 1e6:.0f} um); 1X peak {s['sync_1x_peak_m'] * 1e6:.2f} um at "
                     f"{s['sync_1x_peak_rpm']:.0f} rpm; 1X at 7000 rpm "
                     f"{'n/a' if at7k is None else f'{at7k * 1e6:.2f} um'}")
        if s["waterfall_1x_energy_share"] is not None:
            lines.append(f"waterfall: {s['waterfall_1x_energy_share'] * 100:.0f} % of the energy within 1X's "
                         f"main lobe")
    else:
        lines.append("no complete window of revolutions (rotor not turning?)")
    return Result(data, "\n".join(lines), figs)

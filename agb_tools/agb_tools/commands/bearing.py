"""``agb bearing static | coefficients | table | equilibrium | cd``: the active gas bearing model.

Examples
    agb bearing static --ex 5e-6 --rpm 10000 --voltages 0,0,0,0
    agb bearing static --equilibrium --rpm 4000 --set injection.supply_pressure=4e5
    agb bearing coefficients --rpm 8000 --whirl-ratio 1 --json
    agb bearing table --set injection.supply_pressure=4e5 --pressures 4e5,7e5
    agb bearing static --set injection.enabled=false --ex 10e-6 --rpm 12000   # self-acting
    agb bearing equilibrium --pressures 4e5,6e5,8e5 --speeds 200,2000,4000     # Fig. 4.1-like
    agb bearing cd                                                             # Fig. 3.3-like
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from agb_common.params import load
from agb_tools.cli import Result, UserError
from agb_tools.figures import save_figure


def _floats(text, n=None, name="value"):
    try:
        vals = [float(v) for v in str(text).split(",") if v.strip() != ""]
    except ValueError:
        raise UserError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    if n is not None and len(vals) not in (1, n):
        raise UserError(f"{name}: give 1 or {n} values, got {len(vals)}")
    return vals


def register(sub, common):
    p = sub.add_parser("bearing", help="active gas bearing: MRE static solution, K/D/B* coefficients, tables")
    ss = p.add_subparsers(dest="action", required=True)

    def op(sp):
        sp.add_argument("--ex", type=float, default=0.0, help="journal displacement X (down) [m]")
        sp.add_argument("--ey", type=float, default=0.0, help="journal displacement Y [m]")
        sp.add_argument("--rpm", type=float, default=0.0, help="journal speed [rev/min]")
        sp.add_argument("--voltages", default=None,
                        help="piezo voltages [V]: one value or bottom,top,left,right (default: bias)")
        sp.add_argument("--equilibrium", action="store_true",
                        help="first find the equilibrium under --load (ignores --ex/--ey)")
        sp.add_argument("--load", default=None, help="load X[,Y] in N (default load.weight_share along +X)")
        sp.add_argument("--no-png", action="store_true", help="do not write the pressure-field PNG")

    s = ss.add_parser("static", parents=[common], help="steady pressure field, forces, flows")
    op(s)
    s.set_defaults(func=cmd_static)
    c = ss.add_parser("coefficients", parents=[common], help="K, D (Lund perturbation) and B* at one point")
    op(c)
    c.add_argument("--whirl-ratio", type=float, default=1.0, help="whirl / spin frequency (default 1, synchronous)")
    c.add_argument("--whirl", type=float, default=None, help="whirl frequency [Hz] (overrides --whirl-ratio)")
    c.set_defaults(func=cmd_coefficients)
    t = ss.add_parser("table", parents=[common], help="cached coefficient table over speed (and pressure, bias, layout)")
    t.add_argument("--speeds", default=None, help="speeds in rpm, comma-separated (default table.speeds_rpm)")
    t.add_argument("--pressures", default=None, help="supply pressures in Pa, comma-separated")
    t.add_argument("--biases", default=None, help="bias voltages in V, comma-separated")
    t.add_argument("--layouts", default=None, help="injector layouts: four,bottom,vertical,horizontal,config")
    t.add_argument("--load", default=None, help="load X[,Y] in N (default load.weight_share along +X)")
    t.add_argument("--whirl-ratio", type=float, default=None)
    t.add_argument("--refresh", action="store_true", help="recompute even if cached")
    t.add_argument("--no-png", action="store_true")
    t.set_defaults(func=cmd_table)
    q = ss.add_parser("equilibrium", parents=[common],
                      help="journal equilibrium over supply pressure x speed (thesis Fig. 4.1 / J1 Figs. 17-18)")
    q.add_argument("--pressures", default="4e5,6e5,8e5", help="supply pressures [Pa], comma-separated")
    q.add_argument("--speeds", default="200,1000,2000,3000,4000", help="speeds [rpm], comma-separated")
    q.add_argument("--voltages", default=None, help="piezo voltage(s) [V] (default: bias)")
    q.add_argument("--load", default=None, help="load X[,Y] in N (default load.weight_share along +X)")
    q.add_argument("--no-png", action="store_true")
    q.set_defaults(func=cmd_equilibrium)
    d = ss.add_parser("cd", parents=[common], help="discharge coefficient Cd(e, u) of thesis eq. 3.8 (Fig. 3.3)")
    d.add_argument("--voltages", default="0,5,9", help="voltages [V] to plot (Fig. 3.3: 0, 5, 9)")
    d.add_argument("--no-png", action="store_true")
    d.set_defaults(func=cmd_cd)


def _bearing(args):
    from agb_plant_sim.bearing import GasBearing
    return GasBearing(load("agb_plant_sim:bearing", args.overrides))


def _load(args, gb):
    if args.load is None:
        return gb.weight_share, 0.0
    v = _floats(args.load, name="--load")
    return (v[0], v[1] if len(v) > 1 else 0.0)


def _volts(args):
    return None if args.voltages is None else _floats(args.voltages, 4, "--voltages")


def _point(args, gb):
    from agb_plant_sim.bearing import rpm_to_rad
    from agb_plant_sim.bearing.equilibrium import EquilibriumError
    om = rpm_to_rad(args.rpm)
    volts = _volts(args)
    volts = None if volts is None else (volts[0] if len(volts) == 1 else volts)
    if args.equilibrium:
        try:
            q = gb.equilibrium(*_load(args, gb), om, voltages=volts)
        except EquilibriumError as exc:
            raise UserError(str(exc)) from None
        return q.eX, q.eY, om, volts
    if math.hypot(args.ex, args.ey) >= gb.h0:
        raise UserError(f"|e| = {math.hypot(args.ex, args.ey):.3g} m must be below the clearance {gb.h0:.3g} m")
    return args.ex, args.ey, om, volts


def _fmt_static(s, gb):
    lines = [f"e = ({s.eX * 1e6:+.3f}, {s.eY * 1e6:+.3f}) um  (|e|/h0 = {math.hypot(s.eX, s.eY) / gb.h0:.3f}),"
             f" {s.omega * 30 / math.pi:.0f} rpm, Lambda = {gb.bearing_number(s.omega):.3f}",
             f"force on journal  FX = {s.force[0]:+.3f} N  FY = {s.force[1]:+.3f} N  "
             f"|F| = {s.load_capacity:.3f} N  attitude = {s.attitude_deg:.2f} deg",
             f"pressure {s.pressure.min() / 1e5:.3f} .. {s.pressure.max() / 1e5:.3f} bar(a)",
             "injector  open  u [V]   Cd          flow [g/min]"]
    for name in ("bottom", "top", "left", "right"):
        op = s.cd[name] > 0 or s.injected[name] != 0
        lines.append(f"{name:8s}  {'yes' if op else 'no ':3s}  {s.voltages[name]:5.2f}  {s.cd[name]:.4e}  "
                     f"{s.injected[name] * 6e4:9.4f}")
    lines.append(f"injected {s.injected_total * 6e4:.4f} g/min, edge outflow {s.edge_outflow * 6e4:.4f} g/min "
                 f"(imbalance {abs(s.injected_total - s.edge_outflow) / max(s.edge_outflow, 1e-30):.1e})")
    return lines


def plot_pressure(s, gb, path: Path) -> str:
    from agb_tools.plotting import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    th = np.degrees(s.theta)
    cs = ax.pcolormesh(th, s.z * 1e3, (s.pressure - gb.pa) / 1e5, shading="auto", cmap="viridis")
    fig.colorbar(cs, ax=ax, label="p - Patm [bar]")
    from matplotlib.patches import Ellipse
    for o in gb.orifices:      # hole outlines (2 r0 wide in arc length, drawn in degrees x mm)
        for a in (np.degrees(o.angle), np.degrees(o.angle) + 360.0):
            ax.add_patch(Ellipse((a, o.z * 1e3), 2 * np.degrees(o.r0 / gb.R), 2 * o.r0 * 1e3,
                                 fill=False, ec="w", lw=0.8))
    ax.set_xlim(0, 360)
    ax.set_xlabel("theta [deg] (0 = bottom, +X down)")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"MRE pressure: e = ({s.eX * 1e6:.1f}, {s.eY * 1e6:.1f}) um, {s.omega * 30 / np.pi:.0f} rpm, "
                 f"F = ({s.force[0]:.1f}, {s.force[1]:.1f}) N", fontsize=9)
    save_figure(fig, path, dpi=120)
    return str(path)


def cmd_static(args) -> Result:
    gb = _bearing(args)
    ex, ey, om, volts = _point(args, gb)
    s = gb.static(ex, ey, om, volts)
    figs = [] if args.no_png else [plot_pressure(s, gb, Path(args.out) / "bearing_pressure.png")]
    return Result(s.to_dict(), "\n".join(_fmt_static(s, gb)), figs)


def cmd_coefficients(args) -> Result:
    gb = _bearing(args)
    ex, ey, om, volts = _point(args, gb)
    whirl = None if args.whirl is None else 2 * math.pi * args.whirl
    c = gb.coefficients(ex, ey, om, whirl_ratio=args.whirl_ratio, voltages=volts, whirl=whirl)
    lines = _fmt_static(c.static, gb)
    lines.append(f"whirl {c.whirl / (2 * math.pi):.2f} Hz;  -dF = K de + D de/dt")
    for name, m, unit in (("K", c.K / 1e6, "MN/m"), ("D", c.D, "N s/m"), ("B*", c.B, "N/V")):
        lines.append(f"{name} [{unit}] = [[{m[0, 0]:+.4g}, {m[0, 1]:+.4g}], [{m[1, 0]:+.4g}, {m[1, 1]:+.4g}]]")
    lines.append("B* columns: ux (vertical pair), uy (horizontal pair); u_i = u0 + s_i u with s = "
                 + ", ".join(f"{n}:{gb.S[i, 0] + gb.S[i, 1]:+g}" for i, n in enumerate(("bottom", "top", "left", "right"))))
    figs = [] if args.no_png else [plot_pressure(c.static, gb, Path(args.out) / "bearing_pressure.png")]
    return Result(c.to_dict(), "\n".join(lines), figs)


def cmd_table(args) -> Result:
    from agb_plant_sim.bearing.table import coefficient_table
    params = load("agb_plant_sim:bearing", args.overrides)
    speeds = None if args.speeds is None else _floats(args.speeds, name="--speeds")
    pressures = None if args.pressures is None else _floats(args.pressures, name="--pressures")
    biases = None if args.biases is None else _floats(args.biases, name="--biases")
    layouts = None if args.layouts is None else [s.strip() for s in args.layouts.split(",") if s.strip()]
    ld = None
    if args.load is not None:
        v = _floats(args.load, name="--load")
        ld = (v[0], v[1] if len(v) > 1 else 0.0)
    try:
        tab = coefficient_table(params, speeds, pressures, biases, layouts, ld, args.whirl_ratio,
                                progress=not args.json, refresh=args.refresh)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    lines = [f"table {tab.key} ({'cached' if tab.from_cache else 'computed'}): {tab.path}",
             "   rpm  pbar   u0  layout      eX[um]  eY[um]  Kxx    Kxy    Kyx    Kyy [MN/m]  "
             "Dxx   Dyy [Ns/m]  Bxx   Byy [N/V]"]
    for ip, p in enumerate(tab.pressures):
        for ib, b in enumerate(tab.biases):
            for il, lay in enumerate(tab.layouts):
                for js, rpm in enumerate(tab.speeds_rpm):
                    K, D, B = tab.K[ip, ib, il, js], tab.D[ip, ib, il, js], tab.B[ip, ib, il, js]
                    lines.append(f"{rpm:6.0f} {p / 1e5:5.2f} {b:4.1f}  {lay:10s} {tab.eX[ip, ib, il, js] * 1e6:7.3f} "
                                 f"{tab.eY[ip, ib, il, js] * 1e6:7.3f} {K[0, 0] / 1e6:6.2f} {K[0, 1] / 1e6:6.2f} "
                                 f"{K[1, 0] / 1e6:6.2f} {K[1, 1] / 1e6:6.2f}  {D[0, 0]:6.1f} {D[1, 1]:6.1f}  "
                                 f"{B[0, 0]:6.2f} {B[1, 1]:6.2f}")
    figs = []
    if not args.no_png:
        from agb_tools.plotting import pyplot
        plt = pyplot()
        fig, axs = plt.subplots(1, 3, figsize=(12, 3.5))
        for ip, p in enumerate(tab.pressures):
            for ib, b in enumerate(tab.biases):
                for il, lay in enumerate(tab.layouts):
                    lab = f"{p / 1e5:.1f} bar {b:.1f} V {lay}"
                    s = tab.speeds_rpm
                    axs[0].plot(s, tab.K[ip, ib, il, :, 0, 0] / 1e6, label="Kxx " + lab)
                    axs[0].plot(s, tab.K[ip, ib, il, :, 0, 1] / 1e6, "--", label="Kxy " + lab)
                    axs[1].plot(s, tab.D[ip, ib, il, :, 0, 0], label="Dxx " + lab)
                    axs[1].plot(s, tab.D[ip, ib, il, :, 1, 1], "--", label="Dyy " + lab)
                    axs[2].plot(s, tab.B[ip, ib, il, :, 0, 0], label="Bxx " + lab)
                    axs[2].plot(s, tab.B[ip, ib, il, :, 1, 1], "--", label="Byy " + lab)
        for a, yl in zip(axs, ("K [MN/m]", "D [N s/m]", "B* [N/V]")):
            a.set_xlabel("speed [rpm]")
            a.set_ylabel(yl)
            a.grid(alpha=0.3)
            a.legend(fontsize=6)
        out = Path(args.out) / "bearing_table.png"
        save_figure(fig, out, dpi=110)
        figs.append(str(out))
    return Result(tab.to_dict(), "\n".join(lines), figs)


def cmd_equilibrium(args) -> Result:
    from agb_plant_sim.bearing import rpm_to_rad
    from agb_plant_sim.bearing.equilibrium import EquilibriumError
    params = load("agb_plant_sim:bearing", args.overrides)
    from agb_plant_sim.bearing import GasBearing
    pressures = _floats(args.pressures, name="--pressures")
    speeds = _floats(args.speeds, name="--speeds")
    volts = _volts(args)
    volts = None if volts is None else (volts[0] if len(volts) == 1 else volts)
    rows: list[Any] = []
    up: dict[Any, Any] = {}
    lines = ["  p [bar]    rpm   eX [um]  eY [um]  vertical (up) [um]   |e|/h0"]
    for p in pressures:
        gb = GasBearing(params.with_overrides({"injection.supply_pressure": p}))
        ld = _load(args, gb)
        e0, up[p] = (0.0, 0.0), []
        for rpm in speeds:
            try:
                q = gb.equilibrium(ld[0], ld[1], rpm_to_rad(rpm), voltages=volts, e0=e0)
            except EquilibriumError as exc:
                raise UserError(f"{p / 1e5:g} bar, {rpm:g} rpm: {exc}") from None
            e0 = (q.eX, q.eY)
            rows.append(dict(supply_pressure=p, rpm=rpm, eX=q.eX, eY=q.eY, eccentricity_ratio=q.eccentricity_ratio))
            up[p].append(-q.eX)
            lines.append(f"{p / 1e5:8.2f} {rpm:7.0f} {q.eX * 1e6:8.3f} {q.eY * 1e6:8.3f} {-q.eX * 1e6:12.3f}"
                         f"        {q.eccentricity_ratio:6.3f}")
    figs = []
    if not args.no_png:
        from agb_tools.plotting import pyplot
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6, 4))
        for p, v in up.items():
            ax.plot(speeds, np.array(v) * 1e6, "o-", label=f"{p / 1e5:g} bar")
        ax.set_xlabel("speed [rpm]")
        ax.set_ylabel("vertical equilibrium position (up) [um]")
        ax.set_title("journal equilibrium (cf. thesis Fig. 4.1, J1 Fig. 18)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend()
        out = Path(args.out) / "bearing_equilibrium.png"
        save_figure(fig, out, dpi=120)
        figs.append(str(out))
    return Result({"points": rows}, "\n".join(lines), figs)


def cmd_cd(args) -> Result:
    from agb_plant_sim.bearing.injection import CdModel
    params = load("agb_plant_sim:bearing", args.overrides)
    dis = params.section("discharge")
    m = CdModel(kind="eu", u_closed=dis.float("closed_voltage", positive=True), eu_pressure_scaling=False,
                eu_fit_max_voltage=dis.float("eu_fit_max_voltage", positive=True))
    e = np.linspace(-50.0, 50.0, 41)
    volts = _floats(args.voltages, name="--voltages")
    curves = {v: [m(7e5, x, v)[0] for x in e] for v in volts}
    lines = ["e/h [%]  " + "  ".join(f"Cd({v:g} V)" for v in volts)]
    for i in range(0, len(e), 5):
        lines.append(f"{e[i]:6.1f}   " + "  ".join(f"{curves[v][i]:.3e}" for v in volts))
    figs = []
    if not args.no_png:
        from agb_tools.plotting import pyplot
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(5, 3.6))
        for v, c in curves.items():
            ax.plot(e / 100, np.array(c) * 1e5, label=f"{v:g} V")
        ax.set_xlabel("e/h (local gap change at the injector)")
        ax.set_ylabel("Cd  [x 1e-5]")
        ax.set_title("thesis eq. 3.8, e/h in percent (cf. Fig. 3.3)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend()
        out = Path(args.out) / "bearing_cd.png"
        save_figure(fig, out, dpi=120)
        figs.append(str(out))
    return Result({"e_over_h": e / 100, "cd": {str(v): c for v, c in curves.items()}}, "\n".join(lines), figs)

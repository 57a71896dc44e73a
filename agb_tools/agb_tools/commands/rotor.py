"""``agb rotor modal|campbell|unbalance``: the rig's rotor FE model (issue 3).

The rotor is built from ``config/rotor.yaml`` (override with ``--set``); the gas
bearing is the nominal linear one of that file unless ``--kxx`` ... ``--dyy`` are
given (N/m, N s/m; force on the rotor ``f = -(K q + D q')`` on node 6's x, y), or
``--bearing mre``: the MRE gas-bearing model (``bearing.yaml``, overrides with
``--bearing-set``, supply pressure ``--pressure``), linearised about its static
equilibrium under the rotor's weight share at each speed, synchronous
coefficients tabulated over speed (cached).
Nodes are 0-based from the disc end: disc/sensor 1, gas bearing 6, ball bearing 15.
X points down (toward the bottom injector), rotor spins about +Z.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from agb_tools.cli import Result, UserError
from agb_tools.figures import save_figure

RPM = 2 * np.pi / 60
_COEFS = ("kxx", "kxy", "kyx", "kyy", "dxx", "dxy", "dyx", "dyy")


def register(sub, common):
    p = sub.add_parser("rotor", help="rotor finite-element model: modes, Campbell, unbalance")
    ss = p.add_subparsers(dest="action", required=True)

    def bearing_opts(s):
        g = s.add_argument_group("gas bearing (default: gas_bearing.nominal of rotor.yaml)")
        g.add_argument("--bearing", choices=("nominal", "mre"), default="nominal",
                       help="nominal linear coefficients, or the MRE model tabulated over speed")
        g.add_argument("--pressure", type=float, default=None,
                       help="with --bearing mre: supply pressure [bar, absolute] (default bearing.yaml)")
        g.add_argument("--bearing-set", dest="bearing_overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="with --bearing mre: override a bearing.yaml parameter")
        for c in _COEFS:
            g.add_argument(f"--{c}", type=float, default=None,
                           help=f"{c} [{'N/m' if c[0] == 'k' else 'N s/m'}]")

    m = ss.add_parser("modal", parents=[common], help="damped modes at one speed")
    m.add_argument("--rpm", type=float, default=0.0, help="spin speed [rpm] (default 0)")
    m.add_argument("--n-modes", type=int, default=None, help="modes to list (default analysis.n_modes)")
    bearing_opts(m)
    m.set_defaults(func=cmd_modal)

    c = ss.add_parser("campbell", parents=[common], help="Campbell diagram, critical speeds, PNG")
    c.add_argument("--rpm-max", type=float, default=None, help="top speed [rpm] (default analysis.speed_max_rpm)")
    c.add_argument("--n-speeds", type=int, default=25, help="speeds from 0 to rpm-max (default 25)")
    c.add_argument("--n-modes", type=int, default=None, help="branches (default analysis.n_modes)")
    c.add_argument("--no-plot", action="store_true", help="skip the PNG")
    bearing_opts(c)
    c.set_defaults(func=cmd_campbell)

    u = ss.add_parser("unbalance", parents=[common], help="unbalance response over speed, PNG")
    u.add_argument("--rpm-min", type=float, default=100.0)
    u.add_argument("--rpm-max", type=float, default=None)
    u.add_argument("--n-speeds", type=int, default=241)
    u.add_argument("--unbalance", type=float, default=None,
                   help="m*e [kg m] (default analysis.unbalance_kgm)")
    u.add_argument("--node-in", type=int, default=None, help="unbalance node (default disc)")
    u.add_argument("--node-out", type=int, default=None, help="output node (default sensor)")
    u.add_argument("--no-plot", action="store_true")
    bearing_opts(u)
    u.set_defaults(func=cmd_unbalance)


def _mre_bearing(args, p):
    """TableBearing of synchronous MRE coefficients over 0..top speed."""
    import math

    from agb_common.params import load
    from agb_plant_sim.bearing.table import coefficient_table
    from agb_plant_sim.rotor import TableBearing
    from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load

    ov = list(args.bearing_overrides)
    if args.pressure is not None:
        if not (math.isfinite(args.pressure) and args.pressure > 1.013):
            raise UserError(f"--pressure must be an absolute supply pressure above ambient [bar], got {args.pressure}")
        ov.append(f"injection.supply_pressure={args.pressure * 1e5}")
    bp = load("agb_plant_sim:bearing", ov)
    top = max(getattr(args, "rpm_max", None) or p.float("analysis.speed_max_rpm", 12000.0), getattr(args, "rpm", 0.0) or 0.0)
    speeds = np.linspace(0.0, top, 25)
    W = gas_bearing_static_load(build_rig(p))
    tab = coefficient_table(bp, speeds_rpm=speeds, load=[W, 0.0], whirl_ratio=1.0,
                            progress=not getattr(args, "json", False))
    ok = tab.ok[0, 0, 0]
    if not ok.all():
        raise UserError(f"the MRE bearing has no equilibrium at {speeds[~ok]} rpm with these parameters")
    K, D = tab.K[0, 0, 0], tab.D[0, 0, 0]
    bearing = TableBearing(node=p.int("gas_bearing.node"), speeds=speeds * RPM, K=K, D=D)
    mid = len(speeds) // 2
    return bearing, {"K": K[mid], "D": D[mid], "source": f"MRE model at {bp.float('injection.supply_pressure') / 1e5:.1f} bar, "
                     f"synchronous, tabulated 0-{top:.0f} rpm (shown: {speeds[mid]:.0f} rpm)",
                     "table": {"speeds_rpm": speeds, "K": K, "D": D, "key": tab.key}}


def _build(args):
    from agb_plant_sim.rotor.rig import build_rig, load_rig_params, nominal_gas_coefficients
    p = load_rig_params(args.overrides)
    if getattr(args, "bearing", "nominal") == "mre":
        gb, bearing = _mre_bearing(args, p)
        return p, build_rig(p, gas_bearing=gb), bearing
    K, D = nominal_gas_coefficients(p)
    given = {c: getattr(args, c) for c in _COEFS if getattr(args, c) is not None}
    for c, v in given.items():
        (K if c[0] == "k" else D)["xy".index(c[1]), "xy".index(c[2])] = v
    model = build_rig(p, gas_K=K, gas_D=D)
    bearing = {"K": K, "D": D, "source": "command line" if given else "rotor.yaml gas_bearing.nominal"}
    return p, model, bearing


def _header(model, bearing):
    K, D = bearing["K"], bearing["D"]
    return (f"rotor: {model.ne} elements, {model.n_nodes} nodes, shaft {model.shaft_mass():.3f} kg, "
            f"disc {model.discs[0].m:.2f} kg @ node {model.meta['disc_node']}, gas bearing node "
            f"{model.meta['gas_bearing_node']}, ball bearing node {model.meta['ball_bearing_node']}\n"
            f"gas bearing ({bearing['source']}): K = [[{K[0,0]:.3g}, {K[0,1]:.3g}], [{K[1,0]:.3g}, "
            f"{K[1,1]:.3g}]] N/m, D = [[{D[0,0]:.3g}, {D[0,1]:.3g}], [{D[1,0]:.3g}, {D[1,1]:.3g}]] N s/m")


def _model_data(model, bearing):
    from agb_plant_sim.rotor.rig import gas_bearing_static_load
    return {"shaft_mass_kg": model.shaft_mass(), "total_mass_kg": model.total_mass(),
            "node_z_m": model.z, "nodes": {k: model.meta[k] for k in
                                            ("disc_node", "sensor_node", "gas_bearing_node",
                                             "ball_bearing_node")},
            "gas_bearing_static_load_N": gas_bearing_static_load(model),
            "gas_bearing": {k: v for k, v in bearing.items()},
            "params_digest": model.meta["params_digest"]}


def cmd_modal(args) -> Result:
    from agb_plant_sim.rotor import modal
    p, model, bearing = _build(args)
    n = args.n_modes or p.int("analysis.n_modes", 8, lo=1)
    if n < 1 or n > 24:
        raise UserError("--n-modes must be 1..24")
    r = modal(model, args.rpm * RPM, n_modes=n)
    rows = r.table()
    lines = [_header(model, bearing), f"speed {args.rpm:.0f} rpm; gas-bearing static load "
             f"{_model_data(model, bearing)['gas_bearing_static_load_N']:.2f} N",
             " mode   freq [Hz]    zeta      log dec   whirl (ratio)"]
    for d in rows:
        lines.append(f" {d['mode']:4d} {d['freq_hz']:10.2f} {d['zeta']:9.4f} {d['log_dec']:10.4f}"
                     f"   {d['whirl']} ({d['whirl_ratio']:+.2f})")
    shapes = {f"mode{i + 1}": {"x": r.shapes[0::4, i], "y": r.shapes[1::4, i]}
              for i in range(len(rows))}
    data = {"rpm": args.rpm, "modes": rows, "shapes_translations": shapes,
            "eigenvalues": [{"re": l.real, "im": l.imag} for l in r.eigenvalues],
            **_model_data(model, bearing)}
    return Result(data, "\n".join(lines))


def cmd_campbell(args) -> Result:
    from agb_plant_sim.rotor import campbell
    p, model, bearing = _build(args)
    rpm_max = args.rpm_max or p.float("analysis.speed_max_rpm", 12000.0, positive=True)
    n = args.n_modes or p.int("analysis.n_modes", 8, lo=1)
    if args.n_speeds < 2 or not (1 <= n <= 24):
        raise UserError("need --n-speeds >= 2 and 1 <= --n-modes <= 24")
    speeds = np.linspace(0.0, rpm_max, args.n_speeds)
    c = campbell(model, speeds, n)
    lines = [_header(model, bearing), f"Campbell 0-{rpm_max:.0f} rpm, {args.n_speeds} speeds, {n} branches",
             "critical speeds (1X crossings):"]
    for d in c.critical:
        lines.append(f"  mode {d['mode']} ({d['whirl']}): {d['rpm']:8.0f} rpm = {d['freq_hz']:.1f} Hz,"
                     f" zeta {d['zeta']:.4f}")
    if not c.critical:
        lines.append("  none in range")
    lines.append("frequencies [Hz] at 0 / max speed: " + ", ".join(
        f"{a:.1f}/{b:.1f}{d}" for a, b, d in zip(c.freq_hz[0], c.freq_hz[-1], c.direction[-1])))
    figs = []
    if not args.no_plot:
        figs.append(str(_plot_campbell(c, Path(args.out))))
    data = {"campbell": c.to_dict(), **_model_data(model, bearing)}
    return Result(data, "\n".join(lines), figs)


def _plot_campbell(c, out: Path) -> Path:
    from agb_tools.figures import plot_campbell
    return Path(save_figure(plot_campbell(c).figure, out / "rotor_campbell.png", dpi=120))


def cmd_unbalance(args) -> Result:
    from agb_plant_sim.rotor import campbell, unbalance_response
    p, model, bearing = _build(args)
    rpm_max = args.rpm_max or p.float("analysis.speed_max_rpm", 12000.0, positive=True)
    me = args.unbalance if args.unbalance is not None else p.float("analysis.unbalance_kgm", positive=True)
    nin = model.meta["disc_node"] if args.node_in is None else args.node_in
    nout = model.meta["sensor_node"] if args.node_out is None else args.node_out
    if not (0 <= nin < model.n_nodes and 0 <= nout < model.n_nodes):
        raise UserError(f"nodes must be 0..{model.n_nodes - 1}")
    if not (0 <= args.rpm_min < rpm_max) or args.n_speeds < 2:
        raise UserError("need 0 <= --rpm-min < --rpm-max and --n-speeds >= 2")
    speeds = np.linspace(args.rpm_min, rpm_max, args.n_speeds)
    u = unbalance_response(model, speeds, me, nin, nout)
    k = int(np.argmax(u["major_axis"]))
    crit = campbell(model, np.linspace(0, rpm_max, 25), 4).critical
    lines = [_header(model, bearing),
             f"unbalance {me * 1e6:.1f} g mm at node {nin}, response at node {nout}",
             f"peak orbit semi-major axis {u['major_axis'][k] * 1e6:.2f} um at {speeds[k]:.0f} rpm "
             f"(|x| {u['amp_x'][k] * 1e6:.2f} um, |y| {u['amp_y'][k] * 1e6:.2f} um)",
             "critical speeds: " + ", ".join(f"{d['rpm']:.0f} rpm ({d['whirl']})" for d in crit)]
    figs = []
    if not args.no_plot:
        figs.append(str(_plot_unbalance(u, Path(args.out), me, nout)))
    data = {"unbalance_kgm": me, "node_in": nin, "node_out": nout, "critical_speeds": crit,
            "response": {k2: u[k2] for k2 in ("speeds_rpm", "amp_x", "amp_y", "phase_x_deg",
                                             "phase_y_deg", "major_axis", "minor_axis")},
            "peak": {"rpm": float(speeds[k]), "major_axis_m": float(u["major_axis"][k])},
            **_model_data(model, bearing)}
    return Result(data, "\n".join(lines), figs)


def _plot_unbalance(u, out: Path, me, node) -> Path:
    from agb_tools.figures import plot_unbalance
    axes = plot_unbalance(u, unbalance_kgm=me, node=node)
    return Path(save_figure(axes[0].figure, out / "rotor_unbalance.png", dpi=120))

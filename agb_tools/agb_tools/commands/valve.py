"""``agb valve loop``: piezo valve hysteresis with and without the local PD loop.

Drives one P-841.3B stack model with the Fig. 2.9 staircase (0 -> 10 -> 0 V),
prints the branch separation (hysteresis width, % of travel) open loop and
with the local discrete PD loop, the closed-loop pole magnitudes over the
stack's slope range, and writes a Fig. 2.9-style PNG to ``--out``.
"""
from __future__ import annotations

import numpy as np

from agb_common.params import load
from agb_tools.cli import Result
from agb_tools.figures import save_figure


def register(sub, common):
    p = sub.add_parser("valve", help="piezo injector valves (hysteresis, local PD loop)")
    ss = p.add_subparsers(dest="action", required=True)
    s = ss.add_parser("loop", parents=[common],
                      help="staircase hysteresis with and without the local PD loop (Fig. 2.9)")
    s.add_argument("--step-v", type=float, default=None,
                   help="stair height [V] (default: staircase.step_v of valve.yaml)")
    s.add_argument("--dwell", type=float, default=None,
                   help="time per stair [s] (default: staircase.dwell of valve.yaml)")
    s.add_argument("--no-plot", action="store_true", help="skip the PNG")
    s.add_argument("--ros", action="store_true",
                   help="also run the staircase through the node graph (valve_node, recorder_node): bags "
                        "in OUT/bags/valve_staircase_{open_loop,pd}, widths from the bags, "
                        "valve_hysteresis_bag.png")
    s.set_defaults(func=loop)


def loop(args) -> Result:
    from agb_plant_sim.piezo_valve import (
        DiscretePD,
        PIHysteresis,
        ValveParams,
        hysteresis_width,
        literal_pd_matrix,
        staircase_response,
    )
    from agb_tools.cli import UserError

    params = load("agb_plant_sim:valve", args.overrides)
    prm = ValveParams.from_params(params)
    step_v = args.step_v if args.step_v is not None else params.float("staircase.step_v", positive=True)
    dwell = args.dwell if args.dwell is not None else params.float("staircase.dwell", positive=True)
    if not (0 < step_v <= prm.u_max) or not (prm.sample_time <= dwell <= 10.0):
        raise UserError(f"need 0 < step-v <= {prm.u_max} V and {prm.sample_time} s <= dwell <= 10 s")

    ol = staircase_response(prm, closed_loop=False, step_v=step_v, dwell=dwell)
    cl = staircase_response(prm, closed_loop=True, step_v=step_v, dwell=dwell)
    w_ol = hysteresis_width(ol["levels"], ol["settled"], prm.travel)
    w_cl = hysteresis_width(cl["levels"], cl["settled"], prm.travel)

    hyst = PIHysteresis(prm)
    g_lo, g_hi = hyst.slope_range
    pd = DiscretePD(prm.kp, prm.kd, prm.derivative_filter, prm.sample_time)
    gs = np.linspace(g_lo, g_hi, 41)
    pole_mag = [float(np.abs(pd.poles(g)).max()) for g in gs]
    g_margin = 1.0 / abs(-(prm.kp + prm.derivative_filter * prm.kd)
                         + prm.sample_time * prm.derivative_filter * prm.kp)
    lit = float(np.abs(np.linalg.eigvals(literal_pd_matrix(prm.kp, prm.kd, prm.sample_time))).max())

    data = {
        "model": "prandtl_ishlinskii",
        "width_open_loop": w_ol, "width_closed_loop": w_cl,
        "a0_m_per_V": hyst.a0, "c_m_per_V": hyst.c,
        "slope_range": [g_lo, g_hi],
        "pd": {"kp": prm.kp, "kd": prm.kd, "derivative_filter": prm.derivative_filter,
               "sample_time": prm.sample_time, "feedforward": prm.reference_feedforward,
               "max_pole_magnitude": max(pole_mag),
               "pole_magnitude_at_slope": {"min": pole_mag[0], "unit": float(np.abs(pd.poles(1.0)).max()),
                                           "max": pole_mag[-1]},
               "stable_for_slope_below": g_margin,
               "literal_pd_max_pole_magnitude": lit},
        "staircase": {"step_v": step_v, "dwell": dwell,
                      "levels": ol["levels"], "open_loop_um": ol["settled"] * 1e6,
                      "closed_loop_um": cl["settled"] * 1e6},
    }
    text = "\n".join([
        "piezo valve (P-841.3B, Prandtl-Ishlinskii), staircase "
        f"0->{prm.u_max:g}->0 V in {step_v:g} V stairs of {dwell * 1e3:g} ms",
        f"  hysteresis width, open loop : {100 * w_ol:6.2f} % of travel "
        f"({w_ol * prm.travel * 1e6:.2f} um)",
        f"  hysteresis width, with PD   : {100 * w_cl:6.2f} % of travel "
        f"({w_cl * prm.travel * 1e6:.2f} um)",
        f"  local PD: KP={prm.kp:g} V/V, KD={prm.kd:g} V s/V, N={prm.derivative_filter:.2f} 1/s, "
        f"Ts={prm.sample_time * 1e3:g} ms, feedforward={'on' if prm.reference_feedforward else 'off'}",
        f"  closed-loop |z| over stack slopes {g_lo:.3f}..{g_hi:.3f} V/V: "
        f"{min(pole_mag):.3f}..{max(pole_mag):.3f} (stable for slope < {g_margin:.3f})",
        f"  literal PD (KD/Ts, no filter): max |z| = {lit:.1f}  (unstable)",
    ])
    figures = []
    if not args.no_plot:
        figures.append(str(_plot(args.out, prm, ol, cl, w_ol, w_cl)))
    if getattr(args, "ros", False):
        text += "\n" + _over_ros(args, prm, step_v, dwell, data, figures)
    return Result(data, text, figures)


def _over_ros(args, prm, step_v, dwell, data, figures) -> str:
    """The staircase through valve_node, recorded and read back from the bags."""
    import os

    from agb_plant_sim.piezo_valve import hysteresis_width
    from agb_tools.valve_staircase import plot_staircases, run_staircase, staircase_from_bag
    got = {}
    for name, closed in (("open_loop", False), ("pd", True)):
        ns = f"/valve_staircase_{os.getpid()}"
        bag = args.out / "bags" / f"valve_staircase_{name}"
        run_staircase(bag, closed_loop=closed, step_v=step_v, dwell=dwell, namespace=ns,
                      valve_overrides=list(args.overrides or []))
        got[name] = staircase_from_bag(bag, ns)
    w = {k: hysteresis_width(g["levels"], g["settled"], prm.travel) for k, g in got.items()}
    data["over_ros"] = {"width_open_loop": w["open_loop"], "width_closed_loop": w["pd"],
                        "steps": int(got["pd"]["step"].size),
                        "bags": [str(args.out / "bags" / f"valve_staircase_{k}") for k in got],
                        "open_loop_um": got["open_loop"]["settled"] * 1e6,
                        "closed_loop_um": got["pd"]["settled"] * 1e6}
    if not args.no_plot:
        figures.append(str(plot_staircases(args.out / "valve_hysteresis_bag.png", got["open_loop"], got["pd"],
                                           w["open_loop"], w["pd"], prm.travel, prm.u_max)))
    return "\n".join([
        f"through the node graph (valve_node, recorded, read from the bags; {got['pd']['step'].size} steps each):",
        f"  hysteresis width, open loop : {100 * w['open_loop']:6.2f} % of travel",
        f"  hysteresis width, with PD   : {100 * w['pd']:6.2f} % of travel"])


def _plot(out, prm, ol, cl, w_ol, w_cl):
    from agb_tools.figures import hysteresis_axes
    from agb_tools.plotting import pyplot
    plt = pyplot()

    out.mkdir(parents=True, exist_ok=True)
    path = out / "valve_hysteresis.png"
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    hysteresis_axes(ax, ol, cl, w_ol, w_cl, prm.u_max, prm.travel)
    ax.legend(loc="upper left")
    ins = ax.inset_axes([0.62, 0.08, 0.35, 0.3])
    ins.plot(ol["t"], ol["ref"], color="k", lw=1)
    ins.set_xlabel("Time [s]", fontsize=7)
    ins.set_ylabel("Input [V]", fontsize=7)
    ins.tick_params(labelsize=6)
    ax.set_title("Piezo valve hysteresis (cf. thesis Fig. 2.9), model")
    save_figure(fig, path, dpi=120)
    return path

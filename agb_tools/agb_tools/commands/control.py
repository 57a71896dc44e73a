"""``agb control design|rootlocus|frf|margins|sensitivity|schedule``: the model-based controllers on the design model.

``margins`` (issue 14): eigenvalues, first-pair damping, disk margins of the sampled loop with the
valves across speed per controller, robustness over the uncertainty box (agb_controller/margins.py).
``schedule``: the gain-scheduled LQR's design grid and its gains against speed (scheduled_lqr.py).
``sensitivity``: the output sensitivity S = (I - P K)^-1 of the sampled loop at the running speed
(the steady 1X unbalance response relative to off is S in the unbalance's direction) across speed,
and sigma_max |S| against frequency at a few speeds.

``design``: the linear design model at the operating point of
``controller.yaml`` ``lqr`` (J4: 8,000 rpm, 4 bar, 5 V; pressure and bias are
the simulated plant's, ``plant.yaml`` ``fe_linear``), its pseudo-modal
(modal truncation) reduction to 8 states and how well it matches the full
144-state model, the LQR gains K, Ki and observer gain L (J4 eqs. 21-29), the
first two modes' natural frequencies and damping ratios open loop, with the
PID of ``controller.yaml`` ``pid`` (J4 eq. 20, discrete, as pid.py runs it)
and with the LQR (regulator poles), and the stability of both controllers on
the FULL discretised model over 0-12,000 rpm (designed once, applied at all
speeds, as J4).

``rootlocus``: J4 Fig. 4, the first two eigenvalue pairs of the design model
under decoupled PD feedback, Kp from 0 to ``--kp-max`` (Kd = 0) and Kd from 0
to ``--kd-max`` (Kp = 0), with damping-ratio lines; PNG to ``--out``.

``--set`` overrides ``controller.yaml`` (e.g. ``--set lqr.state_unit=2e-4``);
``--plant-set`` overrides ``plant.yaml`` for the design model.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from agb_tools.cli import Result, UserError
from agb_tools.figures import save_figure


def register(sub, common):
    p = sub.add_parser("control", help="model-based control design: LQR with observer, PID root locus")
    ss = p.add_subparsers(dest="action", required=True)

    def shared(s):
        s.add_argument("--rpm", type=float, default=None,
                       help="design speed [rpm] (default lqr.design_speed_rpm, J4: 8000)")
        s.add_argument("--plant-set", dest="plant_overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="override a plant.yaml parameter for the design model")

    d = ss.add_parser("design", parents=[common],
                      help="LQR + observer gains, eigenvalues open/PID/LQR, stability over speed")
    shared(d)
    d.add_argument("--speeds", default="0:12000:1000",
                   help="speeds for the full-model stability check, start:stop:step or a comma list [rpm] "
                        "(default 0:12000:1000; 'none' to skip)")
    d.set_defaults(func=cmd_design)

    r = ss.add_parser("rootlocus", parents=[common], help="root locus of the PID gains (J4 Fig. 4), PNG")
    shared(r)
    r.add_argument("--kp-max", type=float, default=-4e6, help="end of the Kp sweep [V/m] (default -4e6, J4; negative values as --kp-max=-1e6)")
    r.add_argument("--kd-max", type=float, default=250.0, help="end of the Kd sweep [V s/m] (default 250, J4)")
    r.add_argument("--n", type=int, default=201, help="points per sweep (default 201)")
    r.add_argument("--no-plot", action="store_true", help="skip the PNG")
    r.set_defaults(func=cmd_rootlocus)

    f = ss.add_parser("frf", parents=[common],
                      help="horizontal FRF to a disc force for a sweep of J3's P gain (J3 Figs. 13-14), PNG")
    f.add_argument("--rpm", type=float, default=2000.0, help="speed [rpm] (default 2000, J3)")
    f.add_argument("--pressure", type=float, default=7.0, help="supply pressure [bar abs] (default 7, J3)")
    f.add_argument("--kp", default="0,-0.5e5,-1e5,-1.5e5,-2e5",
                   help="P gains in agb's sign [V/m] (J3's +0.5e5 is -0.5e5 here); default J3's sweep")
    f.add_argument("--valve-slope", type=float, default=None,
                   help="include the piezo valves' small-signal dynamics at this stack slope [V/V] "
                        "(0.605 for minor loops, 1.0 on average); default: quasi-static B*")
    f.add_argument("--controllers", default=None,
                   help="instead of the Kp sweep, compare controllers of controller.yaml, e.g. "
                        "open,pid,lqr (J4 Fig. 6: --rpm 0 --pressure 4); both directions are plotted")
    f.add_argument("--fmin", type=float, default=50.0)
    f.add_argument("--fmax", type=float, default=400.0)
    f.add_argument("--no-plot", action="store_true", help="skip the PNG")
    f.set_defaults(func=cmd_frf)

    m = ss.add_parser("margins", parents=[common],
                      help="eigenvalues, first-pair damping and disk margins across speed per controller, "
                           "robustness over the model's uncertainty (issue 14), PNG")
    m.add_argument("--speeds", default="0:12000:500",
                   help="speeds, start:stop:step or a comma list [rpm] (default 0:12000:500)")
    m.add_argument("--controllers", default="p,pid,pid_retuned,lqr,lqr_scheduled",
                   help="controller modes of controller.yaml (default p,pid,pid_retuned,lqr,lqr_scheduled)")
    m.add_argument("--valve-slope", type=float, default=None,
                   help="stack slope of the valves' small-signal model [V/V] (default: the slope after a "
                        "reversal, 0.60; 0 = no valves, quasi-static B*)")
    m.add_argument("--samples", type=int, default=0,
                   help="Monte Carlo samples over the uncertainty box (margins.UNCERTAINTY; with the nominal "
                        "model and each parameter at its ends; default 0: no uncertainty sweep)")
    m.add_argument("--corners", action="store_true",
                   help="also every corner of the uncertainty box (2^7 cases: long)")
    m.add_argument("--robust-speeds", default="0,3000,6000,7500,9000,10500,12000",
                   help="speeds of the uncertainty sweep [rpm] (default 0,3000,6000,7500,9000,10500,12000)")
    m.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    m.add_argument("--no-plot", action="store_true", help="skip the PNG")
    m.add_argument("--quiet", action="store_true", help="no progress lines")
    m.set_defaults(func=cmd_margins)

    se = ss.add_parser("sensitivity", parents=[common],
                       help="output sensitivity |S| at the running speed (1X) across speed per controller, "
                            "and |S| against frequency at a few speeds (issue 14), PNG")
    se.add_argument("--speeds", default="500:12000:250",
                    help="speeds, start:stop:step or a comma list [rpm] (default 500:12000:250)")
    se.add_argument("--controllers", default="pid_retuned,lqr,lqr_scheduled",
                    help="controller modes of controller.yaml (default pid_retuned,lqr,lqr_scheduled)")
    se.add_argument("--at", default="3000,7500,10000,12000",
                    help="speeds of the |S| against frequency panel [rpm] (default 3000,7500,10000,12000)")
    se.add_argument("--no-plot", action="store_true", help="skip the PNG")
    se.add_argument("--quiet", action="store_true", help="no progress lines")
    se.set_defaults(func=cmd_sensitivity)

    sc = ss.add_parser("schedule", parents=[common],
                       help="gain-scheduled LQR (lqr_scheduled): design grid, gains against speed, PNG")
    sc.add_argument("--no-plot", action="store_true", help="skip the PNG")
    sc.set_defaults(func=cmd_schedule)


def cmd_frf(args) -> Result:
    import math

    from agb_common.params import load
    from agb_controller.frf import closed_loop_frf, p_controller_tf

    try:
        kps = [float(k) for k in args.kp.split(",") if k.strip()]
    except ValueError:
        raise UserError(f"--kp: expected comma-separated numbers, got {args.kp!r}") from None
    vals = [args.rpm, args.pressure, args.fmin, args.fmax] + kps
    if not all(math.isfinite(v) for v in vals) or not (0 <= args.rpm <= 12000):
        raise UserError("--rpm must lie in 0..12000 and all numbers be finite")
    if args.pressure <= 1.013 or not (0 < args.fmin < args.fmax):
        raise UserError("need --pressure above ambient [bar abs] and 0 < --fmin < --fmax")
    cp = load("agb_controller:controller", args.overrides)
    ts, cutoff = cp.float("sample_time", positive=True), cp.float("p.cutoff", positive=True)
    pp = load("agb_plant_sim:plant", [f"fe_linear.bearing_overrides=['injection.supply_pressure={args.pressure * 1e5}']"])
    freqs = np.linspace(args.fmin, args.fmax, 351)
    if args.controllers:
        return _frf_compare(args, cp, pp, freqs, ts)
    curves, lines = {}, [f"horizontal FRF |Y/Fy| at {args.rpm:.0f} rpm, {args.pressure:g} bar, P control "
                         f"(low-pass {cutoff:g} Hz), valves: "
                         + ("quasi-static B*" if args.valve_slope is None else f"small-signal, slope {args.valve_slope}")]
    for kp in kps:
        ctrl = None if kp == 0 else (lambda z, kp=kp: p_controller_tf(z, [kp, kp], cutoff, ts))
        r = closed_loop_frf(args.rpm, freqs, ctrl, pp, ts, args.valve_slope)
        a = np.abs(r["H"][:, 1, 1])
        i = int(a.argmax())
        curves[kp] = a
        lines.append(f"  Kp = {kp:10.3g} V/m: peak {a[i] * 1e3:.4f} mm/N at {freqs[i]:.0f} Hz")
    figs = []
    if not args.no_plot:
        from agb_tools.figures import _pyplot
        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for kp, a in curves.items():
            ax.plot(freqs, a * 1e3, label="no control" if kp == 0 else f"Kp = {kp:.2g} V/m (J3: {-kp:.2g})")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("amplitude [mm/N]")
        ax.set_title(f"Horizontal FRF, {args.rpm:.0f} rpm, {args.pressure:g} bar (cf. J3 Figs. 13-14, thesis Fig. 4.4)",
                     fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        figs.append(save_figure(fig, Path(args.out) / "frf_kp_sweep.png"))
    return Result({"freqs_hz": freqs, "amplitude_m_per_N": {str(k): v for k, v in curves.items()},
                   "rpm": args.rpm, "pressure_bar": args.pressure, "valve_slope": args.valve_slope},
                  "\n".join(lines), figs)


def _params(args):
    from agb_common.params import load

    cp = load("agb_controller:controller", args.overrides)
    ov = list(cp.get_any("lqr.plant_overrides", []) or []) + list(args.plant_overrides)
    extra = {"lqr.plant_overrides": ov}
    if args.rpm is not None:
        if not (math.isfinite(args.rpm) and 0 <= args.rpm):
            raise UserError(f"--rpm must be a finite non-negative speed, got {args.rpm}")
        extra["lqr.design_speed_rpm"] = float(args.rpm)
    cp = cp.with_overrides(extra)
    plant = load("agb_plant_sim:plant", ov)
    return cp, plant


def _design(cp):
    from agb_controller.lqr import design_from_params
    try:
        return design_from_params(cp)
    except ValueError as exc:
        raise UserError(f"LQR design: {exc}") from None


def _speeds(spec: str):
    if spec.strip().lower() == "none":
        return []
    try:
        if ":" in spec:
            a, b, c = (float(x) for x in spec.split(":"))
            if c <= 0:
                raise ValueError
            out = np.arange(a, b + 0.5 * c, c)
        else:
            out = np.array([float(x) for x in spec.split(",") if x.strip()])
    except ValueError:
        raise UserError(f"--speeds: expected start:stop:step or a comma list of rpm, got {spec!r}") from None
    if not np.all(np.isfinite(out)) or np.any(out < 0):
        raise UserError(f"--speeds: speeds must be finite and >= 0, got {spec!r}")
    return out


def _modes(lam_c):
    from agb_controller.root_locus import summary
    s = summary(lam_c)
    return {"eigenvalues": s["eigenvalues"], "fn_hz": s["fn_hz"], "zeta": s["zeta"]}


def cmd_design(args) -> Result:
    from agb_controller.design_model import operating_point, reduction_check
    from agb_controller.lqr import discrete_to_continuous, full_model_stability
    from agb_controller.root_locus import pid_discrete_matrix

    cp, plant = _params(args)
    speeds = _speeds(args.speeds)
    t0 = time.perf_counter()
    d = _design(cp)
    t_design = time.perf_counter() - t0
    dm, ts = d.dm, d.dm.ts
    chk = reduction_check(dm)
    pid = {"kp": cp.floats("pid.kp", 2), "ki": cp.floats("pid.ki", 2), "kd": cp.floats("pid.kd", 2),
           "cutoff_hz": cp.float("pid.derivative_cutoff", positive=True)}
    pid_z = np.linalg.eigvals(pid_discrete_matrix(dm.F, dm.G, dm.Cr, pid["kp"], pid["ki"], pid["kd"],
                                                  pid["cutoff_hz"], ts))
    ol, pm, lq = _modes(dm.lam), _modes(discrete_to_continuous(pid_z, ts)), \
        _modes(discrete_to_continuous(d.reg_poles, ts))
    t1 = time.perf_counter()
    stab = full_model_stability(d, speeds, plant, pid) if len(speeds) else []
    t_stab = time.perf_counter() - t1
    fm = dm.full
    data = {
        "operating_point": {"rpm": dm.rpm, **operating_point(plant), "sample_time": ts,
                            "film_K": fm.K, "film_D": fm.D, "b_star": fm.Bstar},
        "reduction": {"n_states": dm.F.shape[0], "method": "modal truncation, real companion blocks "
                      "[eta1..eta4, deta1..deta4]",
                      "lam_full": chk["lam_full"], "lam_reduced": chk["lam_reduced"],
                      "dc_gain_full": chk["dc_full"], "dc_gain_reduced": chk["dc_reduced"],
                      "dc_rel_error": chk["dc_rel_error"],
                      "frf_max_rel_error_50_400hz": float(chk["rel_error"].max()),
                      "frf_max_rel_error_100_160hz": float(chk["rel_error"][(chk["freqs_hz"] >= 100)
                                                                            & (chk["freqs_hz"] <= 160)].max())},
        "lqr": {"K": d.K, "Ki": d.Ki, "L": d.L, "K_norm": float(np.linalg.norm(d.K)),
                "Ki_norm": float(np.linalg.norm(d.Ki)), "L_norm": float(np.linalg.norm(d.L)),
                "R1": np.diag(d.Q) * d.state_unit ** 2, "R2": np.diag(d.R), "state_unit_m": d.state_unit,
                "observer_speed": d.observer_speed,
                "regulator_poles_z": d.reg_poles, "regulator_poles_s": discrete_to_continuous(d.reg_poles, ts),
                "observer_poles_z": d.obs_poles, "observer_poles_s": discrete_to_continuous(d.obs_poles, ts)},
        "modes": {"open_loop": ol, "pid": pm, "lqr": lq,
                  "zeta_ratio_pid": pm["zeta"] / ol["zeta"], "zeta_ratio_lqr": lq["zeta"] / ol["zeta"]},
        "pid": pid,
        "stability_full_model": stab,
        "timing_s": {"design": t_design, "stability_check": t_stab},
    }
    text = _design_text(data)
    return Result(data, text)


def _fmt_mat(m, fmt="{:11.4g}"):
    return "\n".join("      [" + " ".join(fmt.format(v) for v in row) + " ]" for row in np.atleast_2d(m))


def _design_text(d) -> str:
    op, red, lq, md = d["operating_point"], d["reduction"], d["lqr"], d["modes"]
    L = [f"design model at {op['rpm']:.0f} rpm, injection {op['supply_pressure_pa'] / 1e5:.1f} bar, "
         f"u0 = {op['bias_voltage']:g} V, Ts = {op['sample_time'] * 1e3:g} ms",
         f"  B* [N/V]:\n{_fmt_mat(op['b_star'], '{:9.4f}')}",
         f"  reduction: 144 -> {red['n_states']} states ({red['method']})",
         "    kept eigenvalues [1/s]: " + ", ".join(f"{l.real:.2f}{l.imag:+.2f}j" for l in red["lam_reduced"]),
         f"    DC gain error {100 * red['dc_rel_error']:.2f} %, FRF error max "
         f"{100 * red['frf_max_rel_error_100_160hz']:.2f} % (100-160 Hz), "
         f"{100 * red['frf_max_rel_error_50_400hz']:.2f} % (50-400 Hz)",
         f"LQR (R1 = diag({', '.join(f'{v:g}' for v in lq['R1'])}) on states in units of "
         f"{lq['state_unit_m'] * 1e3:g} mm, R2 = diag({', '.join(f'{v:g}' for v in lq['R2'])})):",
         f"  K [V/m | V s/m] (|K| = {lq['K_norm']:.4g}):\n{_fmt_mat(lq['K'])}",
         f"  Ki [V/m per sample] (|Ki| = {lq['Ki_norm']:.4g}):\n{_fmt_mat(lq['Ki'])}",
         f"  |L| = {lq['L_norm']:.4g}; observer poles (z, x{lq['observer_speed']:g} of J4 in s): "
         + ", ".join(f"{abs(z):.3f}" for z in lq["observer_poles_z"]),
         "  regulator poles |z|: " + ", ".join(f"{abs(z):.4f}" for z in lq["regulator_poles_z"]),
         "first two modes        fn [Hz]          zeta           zeta / open loop"]
    for name in ("open_loop", "pid", "lqr"):
        m = md[name]
        ratio = md.get(f"zeta_ratio_{name}")
        L.append(f"  {name:<10}  {m['fn_hz'][0]:7.1f} {m['fn_hz'][1]:7.1f}   "
                 f"{m['zeta'][0]:6.3f} {m['zeta'][1]:6.3f}"
                 + (f"     x{ratio[0]:.1f}  x{ratio[1]:.1f}" if ratio is not None else ""))
    if d["stability_full_model"]:
        L.append("full 144-state model (designed once, applied at each speed): max Re s of the moved poles [1/s]")
        L.append("     rpm     LQR  at [Hz] (open loop)      PID")
        for r in d["stability_full_model"]:
            a, b = r["lqr"], r.get("pid")
            L.append(f"  {r['rpm']:6.0f} {a['max_re_s']:9.4f}{' ' if a['stable'] else '!'}"
                     f" {a['worst_hz']:6.0f} ({a['worst_open_loop_re_s']:8.4f})"
                     + (f" {b['max_re_s']:9.3f}{' ' if b['stable'] else '!'}"
                        f"{' (integrator)' if not b['stable'] and b['worst_hz'] < 1 else ''}" if b else ""))
        L.append("  ! = unstable. 'at': frequency of the least damped moved pole, with the Re s of the same")
        L.append("  mode open loop (undamped FE modes the loop cannot move are set aside). Thin margins are")
        L.append("  the plant's own: a ~1.6 kHz flexible mode with zeta ~ 1e-5 (no structural damping).")
        L.append("  PID: J4's Ki has the sign of Kp, a slow real pole (see controller.yaml).")
    t = d["timing_s"]
    L.append(f"design {t['design']:.2f} s, stability check {t['stability_check']:.2f} s")
    return "\n".join(L)


def cmd_rootlocus(args) -> Result:
    from agb_controller.design_model import modal_frequencies
    from agb_controller.lqr import discrete_to_continuous
    from agb_controller.root_locus import root_locus

    if not (2 <= args.n <= 5000):
        raise UserError(f"--n must lie in 2..5000, got {args.n}")
    if not (math.isfinite(args.kp_max) and math.isfinite(args.kd_max)):
        raise UserError("--kp-max and --kd-max must be finite")
    cp, _ = _params(args)
    d = _design(cp)
    dm = d.dm
    rl = root_locus(dm, np.linspace(0.0, args.kp_max, args.n), np.linspace(0.0, args.kd_max, args.n))
    wn_p, z_p = modal_frequencies(rl["kp_tracks"])
    wn_d, z_d = modal_frequencies(rl["kd_tracks"])

    def first_unstable(st, vals):
        bad = np.where(~st)[0]
        return float(vals[bad[0]]) if len(bad) else None

    data = {"design_rpm": dm.rpm, "kp": rl["kp"], "kd": rl["kd"],
            "kp_tracks": rl["kp_tracks"], "kd_tracks": rl["kd_tracks"],
            "kp_first_unstable": first_unstable(rl["kp_stable"], rl["kp"]),
            "kd_first_unstable": first_unstable(rl["kd_stable"], rl["kd"])}
    lines = [f"root locus on the design model at {dm.rpm:.0f} rpm (first two pairs; agb sign: e = r - y)",
             "  Kp [V/m]    fn1 [Hz] fn2 [Hz]  zeta1  zeta2   (Kd = 0)"]
    for i in np.unique(np.linspace(0, args.n - 1, 9).astype(int)):
        lines.append(f"  {rl['kp'][i]:10.3g}  {wn_p[i, 0] / 2 / np.pi:8.1f} {wn_p[i, 1] / 2 / np.pi:8.1f}"
                     f"  {z_p[i, 0]:6.3f} {z_p[i, 1]:6.3f}{'' if rl['kp_stable'][i] else '  unstable'}")
    lines.append("  Kd [V s/m]  fn1 [Hz] fn2 [Hz]  zeta1  zeta2   (Kp = 0)")
    for i in np.unique(np.linspace(0, args.n - 1, 6).astype(int)):
        lines.append(f"  {rl['kd'][i]:10.3g}  {wn_d[i, 0] / 2 / np.pi:8.1f} {wn_d[i, 1] / 2 / np.pi:8.1f}"
                     f"  {z_d[i, 0]:6.3f} {z_d[i, 1]:6.3f}{'' if rl['kd_stable'][i] else '  unstable'}")
    if data["kp_first_unstable"] is not None:
        lines.append(f"  Kp sweep unstable from Kp = {data['kp_first_unstable']:.3g} V/m "
                     f"(-Kp B* exceeds the film stiffness: static divergence)")
    figures = []
    if not args.no_plot:
        from agb_controller.root_locus import summary
        pid = cp.floats("pid.kp", 2), cp.floats("pid.ki", 2), cp.floats("pid.kd", 2)
        from agb_controller.root_locus import pid_discrete_matrix
        zp = np.linalg.eigvals(pid_discrete_matrix(dm.F, dm.G, dm.Cr, *pid,
                                                   cp.float("pid.derivative_cutoff", positive=True), dm.ts))
        marks = {"PID (J4 gains)": summary(discrete_to_continuous(zp, dm.ts))["eigenvalues"],
                 "LQR": summary(discrete_to_continuous(d.reg_poles, dm.ts))["eigenvalues"]}
        figures.append(str(_plot(args.out, rl, dm, marks)))
    return Result(data, "\n".join(lines), figures)


def _plot(out, rl, dm, marks):
    from agb_tools.plotting import pyplot
    plt = pyplot()

    out.mkdir(parents=True, exist_ok=True)
    path = out / "root_locus.png"
    fig, ax = plt.subplots(figsize=(7.2, 6.0))
    lam0 = rl["kp_tracks"][0]
    for j, (mk, name) in enumerate(zip(("^", "s"), ("Initial (backward)", "Initial (forward)"))):
        for sgn in (1, -1):
            ax.plot(rl["kp_tracks"][:, j].real, sgn * rl["kp_tracks"][:, j].imag, "-", color="C0",
                    lw=1.2, label="Kp increase (Kd = 0)" if j == 0 and sgn == 1 else None)
            ax.plot(rl["kd_tracks"][:, j].real, sgn * rl["kd_tracks"][:, j].imag, "-", color="C3",
                    lw=1.2, label="Kd increase (Kp = 0)" if j == 0 and sgn == 1 else None)
            ax.plot(lam0[j].real, sgn * lam0[j].imag, mk, color="k", ms=7,
                    label=name if sgn == 1 else None)
    for (name, lam), c in zip(marks.items(), ("C2", "C4")):
        ax.plot(lam.real, lam.imag, "x", color=c, ms=8, mew=2, label=name)
        ax.plot(lam.real, -lam.imag, "x", color=c, ms=8, mew=2)
    allre = np.concatenate([rl["kd_tracks"].real.ravel()] + [np.real(v) for v in marks.values()])
    xl = (min(-450.0, np.nanmin(allre) * 1.1), 50.0)
    yl = 1.25 * max(np.abs(lam0.imag).max(), 1.0)
    for z in (0.04, 0.085, 0.13, 0.19, 0.26, 0.38, 0.54, 0.8):
        r = np.linspace(0, 3 * yl, 2)
        ax.plot(-z * r, np.sqrt(1 - z**2) * r, ":", color="0.6", lw=0.8)
        ax.plot(-z * r, -np.sqrt(1 - z**2) * r, ":", color="0.6", lw=0.8)
        x = max(xl[0] * 0.95, -z * yl / np.sqrt(1 - z**2))
        ax.text(x, -x * np.sqrt(1 - z**2) / z * 0.98 if z > 0 else yl, f"{z:g}", fontsize=7, color="0.4")
    ax.set_xlim(*xl)
    ax.set_ylim(-yl, yl)
    ax.set_xlabel("Real(λ) [1/s]")
    ax.set_ylabel("Imag(λ) [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="center left")
    ax.set_title(f"Root locus of the PD gains, design model at {dm.rpm:.0f} rpm (cf. J4 Fig. 4)\n"
                 f"Kp 0 … {rl['kp'][-1]:.3g} V/m, Kd 0 … {rl['kd'][-1]:g} V s/m; dotted: damping ratio",
                 fontsize=9)
    save_figure(fig, path, dpi=120)
    return path


def _frf_compare(args, cp, pp, freqs, ts) -> Result:
    """Open loop vs the controllers of controller.yaml (J4 Fig. 6 style)."""
    from agb_controller.frf import closed_loop_frf, lqr_controller_tf, p_controller_tf, pid_controller_tf

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    bad = [c for c in names if c not in ("open", "p", "pid", "lqr")]
    if bad or not names:
        raise UserError(f"--controllers: unknown {bad or names}; choose from open, p, pid, lqr")
    laws = {"open": None}
    if "p" in names:
        laws["p"] = lambda z: p_controller_tf(z, cp.floats("p.kp", 2), cp.float("p.cutoff"), ts)
    if "pid" in names:
        g = cp.section("pid")
        laws["pid"] = lambda z: pid_controller_tf(z, g.floats("kp", 2), g.floats("ki", 2), g.floats("kd", 2),
                                                  g.float("derivative_cutoff"), ts)
    if "lqr" in names:
        from agb_controller.lqr import design_from_params
        d = design_from_params(cp)
        laws["lqr"] = lambda z: lqr_controller_tf(z, d)
    curves, lines = {}, [f"FRF |X/Fx|, |Y/Fy| at {args.rpm:.0f} rpm, {args.pressure:g} bar"]
    for name in names:
        H = closed_loop_frf(args.rpm, freqs, laws[name], pp, ts)["H"]
        a = np.abs(np.diagonal(H, axis1=1, axis2=2))
        curves[name] = a
        i = a.argmax(axis=0)
        lines.append(f"  {name:>4}: X peak {a[i[0], 0] * 1e6:6.2f} um/N at {freqs[i[0]]:5.0f} Hz, "
                     f"Y peak {a[i[1], 1] * 1e6:6.2f} um/N at {freqs[i[1]]:5.0f} Hz")
    figs = []
    if not args.no_plot:
        from agb_tools.figures import _pyplot
        plt = _pyplot()
        fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for name, a in curves.items():
            for k, ax in enumerate(axes):
                ax.plot(freqs, a[:, k] * 1e6, label=name)
        for k, ax in enumerate(axes):
            ax.set_ylabel(f"{'vertical' if k == 0 else 'horizontal'} [um/N]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[1].set_xlabel("frequency [Hz]")
        axes[0].set_title(f"FRF to a disc force, {args.rpm:.0f} rpm, {args.pressure:g} bar (cf. J4 Fig. 6)",
                          fontsize=9)
        figs.append(save_figure(fig, Path(args.out) / "frf_controllers.png"))
    return Result({"freqs_hz": freqs, "amplitude_m_per_N": {k: v for k, v in curves.items()},
                   "rpm": args.rpm, "pressure_bar": args.pressure}, "\n".join(lines), figs)


# ------------------------------------------------------------------ margins (issue 14)
def _controller_list(spec: str) -> list[str]:
    from agb_controller.pid import MODES
    names = [c.strip() for c in spec.split(",") if c.strip()]
    bad = [c for c in names if c not in MODES or c == "off"]
    if bad or not names:
        raise UserError(f"--controllers: unknown {bad or names}; choose from "
                        f"{', '.join(m for m in MODES if m != 'off')}")
    return names


def _slim(a: dict) -> dict:
    """A margins row for JSON: the closed-loop eigenvalues below 500 Hz (Im >= 0)."""
    out = {k: v for k, v in a.items() if k != "eigenvalues_s"}
    s = np.asarray(a["eigenvalues_s"])
    s = s[(s.imag >= 0) & (s.imag < 2 * math.pi * 500.0)]
    out["eigenvalues_below_500hz"] = [{"re": float(v.real), "im": float(v.imag)} for v in s[np.argsort(s.imag)]]
    return out


def cmd_margins(args) -> Result:
    import sys

    from agb_common.params import load
    from agb_controller import margins as M

    cp = load("agb_controller:controller", args.overrides)
    names = _controller_list(args.controllers)
    speeds = _speeds(args.speeds)
    if not len(speeds) or speeds.max() > 12000.0 + 1e-9:
        raise UserError("--speeds: need at least one speed within 0..12000 rpm (the plant's grid)")
    if args.valve_slope is not None and not (math.isfinite(args.valve_slope) and args.valve_slope < 2.8):
        raise UserError(f"--valve-slope must be finite and below 2.8 (the valves' PD loop limit), got {args.valve_slope}")
    if not (0 <= args.samples <= 10000):
        raise UserError(f"--samples must lie in 0..10000, got {args.samples}")
    show = not (args.quiet or args.json)

    def prog(k, n, *rest):
        if show:
            print(f"  [{k}/{n}] {rest[0]:.0f} rpm" if rest else f"  [{k}/{n}] uncertainty cases",
                  file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    try:
        rows = M.speed_sweep(speeds, names, cp, None, args.valve_slope, progress=prog)
    except ValueError as exc:
        raise UserError(f"margins: {exc}") from None
    t_sweep = time.perf_counter() - t0
    robust = None
    if args.samples or args.corners:
        rsp = _speeds(args.robust_speeds)
        cases = [dict()]                                  # the nominal model
        for k, (lo, nom, hi) in M.UNCERTAINTY.items():     # one parameter at a time at its ends
            cases += [{k: v} for v in (lo, hi) if v != nom]
        cases += M.monte_carlo(args.samples, args.seed)
        if args.corners:
            cases += M.corners()
        robust = M.robustness(rsp, cases, names, cp, progress=prog)
        robust["n_cases"] = len(robust["cases"])
    data = {"speeds_rpm": speeds, "controllers": names, "valve_slope": args.valve_slope
            if args.valve_slope is not None else M.small_signal_slope()[0],
            "rows": [{"rpm": r["rpm"], **{m: _slim(r[m]) for m in ["off"] + names}} for r in rows],
            "uncertainty_box": {k: list(v) for k, v in M.UNCERTAINTY.items()}, "robustness": robust,
            "timing_s": {"sweep": t_sweep, "total": time.perf_counter() - t0}}
    text = _margins_text(data)
    figs = [] if args.no_plot else [_margins_plot(Path(args.out) / "control_margins.png", data)]
    return Result(data, text, figs)


def _margins_text(d) -> str:
    names = d["controllers"]
    L = [f"sampled loop (Ts 0.2 ms) with the valves' small-signal dynamics (stack slope {d['valve_slope']:.3f} V/V), "
         "full FE + MRE model, calibration in force",
         "per speed and controller: growth = largest Re s of the moved poles [1/s] (! = unstable, "
         "> 1 1/s), zeta1 = smallest damping of the first pair (5 Hz .. the first/second-mode split), "
         "zeta2 = the second pair's, DM = disk margin at the valve command up to 1.2 kHz (loop-at-a-time, worst "
         "channel; MIMO lower bound; full = to Nyquist, set by the shaft modes without structural damping), "
         "the gain [dB] / phase [deg] DM guarantees, 1X = steady unbalance response / off"]
    head = f"{'rpm':>6} {'ctrl':<13} {'growth':>8} {'f1 [Hz]':>13} {'zeta1':>6} {'zeta2':>6} {'DM':>6} {'MIMO':>6} " \
           f"{'gain dB':>13} {'PM':>5} {'1X':>5} {'full':>6}"
    L.append(head)
    for r in d["rows"]:
        o = r["off"]
        L.append(f"{r['rpm']:6.0f} {'off':<13} {o['growth_per_s']:8.2f} "
                 f"{'/'.join(f'{f:.0f}' for f in o['pair1_fn_hz']):>13} {o['zeta_min_pair1']:6.3f} "
                 f"{o['zeta_min_pair2']:6.3f}")
        for m in names:
            a = r[m]
            g = a.get("disk_gain_db", [0.0, 0.0])
            L.append(f"{'':6} {m:<13} {a['growth_per_s']:8.2f}{' ' if a['stable'] else '!'}"
                     f"{'/'.join(f'{f:.0f}' for f in a['pair1_fn_hz']):>12} {a['zeta_min_pair1']:6.3f} "
                     f"{a['zeta_min_pair2']:6.3f} {a['disk_margin']:6.3f} {a['disk_margin_mimo']:6.3f} "
                     f"{g[0]:6.1f}/{g[1]:+5.1f} {a.get('disk_phase_deg', 0.0):5.1f} "
                     f"{a['unbalance_ratio_to_off']:5.2f} {a['disk_margin_full']:6.3f}")
    L.append("over speed (min / max):")
    for m in names:
        dm = [r[m]["disk_margin"] for r in d["rows"]]
        z1 = [r[m]["zeta_min_pair1"] for r in d["rows"]]
        st = all(r[m]["stable"] for r in d["rows"])
        full = [r[m]["disk_margin_full"] for r in d["rows"]]
        L.append(f"  {m:<13} {'stable' if st else 'UNSTABLE somewhere':<19} disk margin min {min(dm):.3f} "
                 f"(at {d['rows'][int(np.argmin(dm))]['rpm']:.0f} rpm; full band {min(full):.3f}), zeta1 min "
                 f"{min(z1):.3f} (at {d['rows'][int(np.argmin(z1))]['rpm']:.0f} rpm)")
    rb = d["robustness"]
    if rb:
        L.append(f"uncertainty ({rb['n_cases']} cases: nominal, each parameter at its ends, Monte Carlo"
                 f"{', corners' if rb['n_cases'] >= 2 ** len(d['uncertainty_box']) else ''}) at "
                 f"{', '.join(f'{r:.0f}' for r in rb['rpms'])} rpm:")
        for m in names:
            x = rb["modes"][m]
            wc = x["worst_case"]
            L.append(f"  {m:<13} worst disk margin {x['worst_disk_margin']:.3f}, worst zeta1 {x['worst_zeta_pair1']:.3f}, "
                     f"stable in {100 * x['stable_fraction']:.0f} % of the cases; disk margin percentiles "
                     f"5/50/95 % {np.percentile(x['disk_margin'], 5):.3f}/{np.percentile(x['disk_margin'], 50):.3f}/"
                     f"{np.percentile(x['disk_margin'], 95):.3f}; worst at "
                     + (", ".join(f"{k}={v:.4g}" for k, v in wc["sample"].items()) or "nominal"))
            L.append(f"  {'':<13} largest 1X / off over the cases per speed: " + ", ".join(
                f"{r:.0f} rpm {u:.3f}" for r, u in zip(rb["rpms"], x["unbalance_ratio_max"]) if r > 0))
    L.append(f"sweep {d['timing_s']['sweep']:.1f} s, total {d['timing_s']['total']:.1f} s")
    return "\n".join(L)


def _margins_plot(path, d) -> str:
    from agb_tools.figures import _STYLE, _pyplot
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    rpm = [r["rpm"] for r in d["rows"]]
    for m in ["off"] + d["controllers"]:
        st = _STYLE.get(m, {})
        z1 = [r[m]["zeta_min_pair1"] for r in d["rows"]]
        z2 = [r[m]["zeta_min_pair2"] for r in d["rows"]]
        axes[0, 0].plot(rpm, z1, marker=".", label=m, **st)
        axes[0, 1].plot(rpm, z2, marker=".", label=m, **st)
        if m == "off":
            continue
        dm = [r[m]["disk_margin"] for r in d["rows"]]
        axes[1, 0].plot(rpm, dm, marker=".", label=m, **st)
        axes[1, 1].plot(rpm, [r[m]["unbalance_ratio_to_off"] for r in d["rows"]], marker=".", label=m, **st)
    axes[0, 0].axhline(0.2, color="tab:red", lw=0.8, label="0.2 (issue 14)")
    axes[0, 0].set_ylabel("first pair: smallest damping ratio")
    axes[0, 1].set_ylabel("second pair: smallest damping ratio")
    axes[1, 0].set_ylabel("disk margin to 1.2 kHz (valve command, worst channel)")
    axes[1, 1].set_ylabel("steady 1X unbalance response / off")
    axes[1, 1].axhline(1.0, color="0.3", lw=0.8)
    axes[1, 1].set_yscale("log")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("rotor speed [rpm]")
    fig.suptitle("Sampled-data loop with the valves across speed (calibrated rig); issue 14", fontsize=10)
    return save_figure(fig, path)


def cmd_sensitivity(args) -> Result:
    import sys

    from agb_common.params import load
    from agb_controller import margins as M

    cp = load("agb_controller:controller", args.overrides)
    names = _controller_list(args.controllers)
    speeds, at = _speeds(args.speeds), _speeds(args.at)
    for nm, sp in (("--speeds", speeds), ("--at", at)):
        if not len(sp) or sp.max() > 12000.0 + 1e-9:
            raise UserError(f"{nm}: need at least one speed within 0..12000 rpm (the plant's grid)")

    def prog(k, n, r):
        if not (args.quiet or args.json):
            print(f"  [{k}/{n}] {r:.0f} rpm", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    rows = M.speed_sweep(speeds, names, cp, margins=False, progress=prog)
    freqs = np.geomspace(5.0, 600.0, 400)
    laws = {m: M.controller_factory(m, cp) for m in names}
    curves = []
    for r in at:
        pl = M.sampled_plant(float(r))
        curves.append({"rpm": float(r), "freqs_hz": freqs,
                       **{m: M.sensitivity_at(pl, laws[m](float(r)), freqs) for m in names}})
    data = {"controllers": names, "rows": [
        {"rpm": r["rpm"], **{m: {"unbalance_ratio_to_off": r[m]["unbalance_ratio_to_off"],
                                 "sync_sensitivity": r[m]["sync_sensitivity"],
                                 "zeta_min_pair1": r[m]["zeta_min_pair1"], "stable": r[m]["stable"]}
                             for m in names}} for r in rows],
            "curves": curves, "timing_s": time.perf_counter() - t0}
    L = ["output sensitivity of the sampled loop with the valves at the running speed: 1X = steady unbalance "
         "response / off (S in the unbalance's direction), |S| = sigma_max S(exp(i Omega Ts))",
         f"{'rpm':>6} " + " ".join(f"{m + ' 1X / |S|':>24}" for m in names)]
    for r in data["rows"]:
        L.append(f"{r['rpm']:6.0f} " + " ".join(
            f"{r[m]['unbalance_ratio_to_off']:12.3f} / {r[m]['sync_sensitivity']:9.3f}" for m in names))
    for m in names:
        past = [r for r in data["rows"] if r["rpm"] >= 8500.0]
        if past:
            w = max(past, key=lambda r: r[m]["unbalance_ratio_to_off"])
            L.append(f"  {m:<13} largest 1X / off from 8,500 rpm on: {w[m]['unbalance_ratio_to_off']:.3f} "
                     f"at {w['rpm']:.0f} rpm")
    figs = [] if args.no_plot else [_sensitivity_plot(Path(args.out) / "sync_sensitivity.png", data)]
    return Result(data, "\n".join(L), figs)


def _sensitivity_plot(path, d) -> str:
    from agb_tools.figures import _STYLE, _pyplot
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 8))
    rpm = [r["rpm"] for r in d["rows"]]
    for m in d["controllers"]:
        st = dict(_STYLE.get(m, {}))
        a1.plot(rpm, [r[m]["unbalance_ratio_to_off"] for r in d["rows"]], label=f"{m}: 1X / off", **st)
        st.pop("ls", None)
        a1.plot(rpm, [r[m]["sync_sensitivity"] for r in d["rows"]], ls=":", lw=1.0,
                label=f"{m}: sigma_max |S(i Omega)|", **st)
    a1.axhline(1.0, color="0.2", lw=0.9)
    a1.set_yscale("log")
    a1.set_xlabel("rotor speed [rpm]")
    a1.set_ylabel("at the running speed")
    a1.set_title("Sensitivity at 1X: steady unbalance response / uncontrolled (solid), worst direction (dotted)",
                 fontsize=9)
    cmap = plt.get_cmap("viridis")
    for k, c in enumerate(d["curves"]):
        col = cmap(k / max(1, len(d["curves"]) - 1))
        for m, ls in (("lqr", "--"), ("lqr_scheduled", "-")):
            if m in c:
                a2.plot(c["freqs_hz"], c[m], color=col, ls=ls, label=f"{m} at {c['rpm']:.0f} rpm")
        a2.axvline(c["rpm"] / 60.0, color=col, lw=0.8, ls=":")
    a2.axhline(1.0, color="0.2", lw=0.9)
    a2.set_xscale("log")
    a2.set_yscale("log")
    a2.set_xlabel("frequency [Hz] (dotted: the 1X of each speed)")
    a2.set_ylabel("sigma_max |S|")
    a2.set_title("Output sensitivity against frequency, frozen speed", fontsize=9)
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def cmd_schedule(args) -> Result:
    from agb_common.params import ParamError, load
    from agb_controller.scheduled_lqr import schedule_from_params

    cp = load("agb_controller:controller", args.overrides)
    try:
        sch = schedule_from_params(cp)
    except (ValueError, ParamError) as exc:
        raise UserError(f"lqr_scheduled: {exc}") from None
    fine = np.linspace(float(sch.rpms[0]), float(sch.rpms[-1]), 241)
    nr, nv, nw = sch.layout
    K = np.array([sch.matrices(r)["K"][:, :nr] for r in fine])
    Kp = np.array([sch.K[i] for i in range(len(sch.rpms))])
    norms = sch.gain_norms(fine)
    data = {"design_speeds_rpm": sch.rpms, "rpm": fine, "K_norm": norms["K"], "Ki_norm": norms["Ki"],
            "L_norm": norms["L"], "K_sync_norm": norms["K_sync"], "K_design_points": Kp,
            "Ki_design_points": sch.Ki, "L_design_points": sch.L, "K_channel_norm": np.linalg.norm(K, axis=2),
            "layout": {"rotor_states": nr, "valve_states": nv, "synchronous_filter_states": nw}}
    lines = ["gain-scheduled LQR (controller.yaml lqr_scheduled: the lqr section's design at each speed"
             + (f", with the valves ({nv} states)" if nv else "")
             + (f", with the synchronous filter ({nw} states)" if nw else "") + ")",
             f"{'rpm':>7} {'|K| ux':>10} {'|K| uy':>10} {'|Ki|':>9} {'|L|':>9} {'|K_1X|':>9}"
             "   (|K|, |L| on the rotor's reduced states)"]
    for i, r in enumerate(sch.rpms):
        lines.append(f"{r:7.0f} {np.linalg.norm(sch.K[i][0, :nr]):10.4g} {np.linalg.norm(sch.K[i][1, :nr]):10.4g} "
                     f"{np.linalg.norm(sch.Ki[i]):9.4g} {np.linalg.norm(sch.L[i][:nr]):9.4g} "
                     f"{np.linalg.norm(sch.K[i][:, nr + nv:]):9.4g}")
    k = norms["K"]
    lines.append(f"|K| varies {100 * (k.max() / k.min() - 1):.1f} % over {sch.rpms[0]:.0f}-{sch.rpms[-1]:.0f} rpm")
    figs = [] if args.no_plot else [schedule_figure(sch, Path(args.out) / "lqr_schedule.png")]
    return Result(data, "\n".join(lines), figs)


def schedule_figure(sch, path, speeds=None) -> str:
    """The scheduled LQR's gains against speed (linear between design points);
    ``speeds``: (min, max) speed of a run to shade."""
    from agb_tools.figures import _pyplot
    plt = _pyplot()
    fine = np.linspace(float(sch.rpms[0]), float(sch.rpms[-1]), 241)
    nr, nv, nw = sch.layout
    K = np.array([sch.matrices(r)["K"] for r in fine])
    norms = sch.gain_norms(fine)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8), sharex=True)
    for c, name in enumerate(("ux", "uy")):
        axes[0].plot(fine, np.linalg.norm(K[:, c, :nr], axis=1), label=f"|K| row {name} (rotor states)")
        if nw:
            axes[0].plot(fine, np.linalg.norm(K[:, c, nr + nv:], axis=1), ls="--",
                         label=f"|K| row {name} on the 1X filter")
    axes[0].plot(sch.rpms, np.linalg.norm(sch.K[:, :, :nr], axis=2), "k.", ms=5)
    axes[0].set_ylabel("|K| per channel [V/m, V s/m]")
    for j in range(min(K.shape[2] // 2, 4)):
        axes[1].plot(fine, K[:, 0, j], label=f"K ux, eta{j + 1}")
    axes[1].set_ylabel("K on the mode displacements [V/m]")
    axes[2].plot(fine, norms["L"], color="tab:blue", label="|L| observer (left)")
    axes[2].set_ylabel("|L| observer")
    ax_ki = axes[2].twinx()
    ax_ki.plot(fine, norms["Ki"], color="tab:orange", label="|Ki| (right)")
    ax_ki.set_ylabel("|Ki| [V/m per sample]")
    ax_ki.legend(fontsize=7, loc="lower right")
    axes[2].set_xlabel("rotor speed [rpm] (dots: design points)")
    for ax in axes:
        if speeds is not None:
            ax.axvspan(*speeds, color="0.9", zorder=0, label="run-up")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_title("Scheduled LQR (lqr_scheduled) gains against speed, linear between design points", fontsize=9)
    return save_figure(fig, path)

"""``agb identify``: simulated hammer test and grey-box identification (J2, J3).

For each speed: the plant model (``plant.yaml``, default the FE rotor on the
MRE bearing) runs at constant speed with its unbalance; a reference is
recorded without impact, then a vertical and a horizontal half-sine impact on
the disc (``identification.yaml``: 20 N, 1 ms, the plastic tip's ~600 Hz);
run-out / 1X are subtracted on the encoder angle, the equivalent 2-DOF model
is fitted by the prediction error method, and its backward / forward modes
are compared with the FE model's own modal analysis at the same speed (same
bearing coefficients). Prints a table and writes a J2 Figs. 7-8 style PNG of
measured vs identified-model impact responses.

``--set`` overrides ``plant.yaml`` (e.g. ``--set noise.displacement_rms=2e-8``),
``--id-set`` overrides ``identification.yaml``. ``--save-bag DIR`` also writes
each simulated test as a bag (``DIR/impact_<rpm>rpm``, the plant's topics).

``--bag PATH``: the same identification from a recorded hammer test
(``DiscDisplacement``, ``RotorSpeed`` and, if recorded, ``ImpactForce``;
:mod:`agb_tools.impact_bag`), with the same table and PNG. The FE model's
modes are the reference when the bag's speed is on the plant's speed grid.
Without a force topic the impacts are found in the response and the hammer
pulse of ``identification.yaml`` is assumed (frequencies and damping do not
depend on its size; the masses do).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agb_common.params import load
from agb_tools.cli import Result, UserError
from agb_tools.figures import save_figure


def register(sub, common):
    p = sub.add_parser("identify", parents=[common],
                       help="simulated hammer impacts + grey-box 2-DOF identification vs FE modes")
    p.add_argument("--rpm", default="0,3000",
                   help="comma-separated speeds [rpm] on the plant's speed grid (default 0,3000)")
    p.add_argument("--id-set", dest="id_overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override identification.yaml (repeatable)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.add_argument("--bag", type=Path, default=None,
                   help="identify from a recorded hammer-test bag instead of a simulated test")
    p.add_argument("--namespace", default=None, help="with --bag: namespace of the topics")
    p.add_argument("--save-bag", type=Path, default=None, metavar="DIR",
                   help="also write each simulated hammer test as a bag in DIR")
    p.set_defaults(func=run)


def _speeds(text: str) -> list[float]:
    try:
        v = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--rpm: expected comma-separated numbers, got {text!r}") from None
    if not v or not all(math.isfinite(x) and x >= 0 for x in v):
        raise UserError(f"--rpm: expected non-negative speeds, got {text!r}")
    return v


def _options(idp, gap_default: float | None):
    """(hammer section, record section, gap, identify_stream options) of
    identification.yaml, every value range-checked (IdentificationConfig: the
    same checks and sample limits as the identifier node)."""
    from agb_identification.config import IdentificationConfig
    cfg = IdentificationConfig.from_params(idp, gap=gap_default)
    opts = cfg.stream_options()
    gap = opts.pop("gap")
    return idp.section("hammer"), idp.section("record"), gap, opts


def run(args) -> Result:
    from agb_identification.experiment import impact_test, plant_modes
    from agb_identification.grey_box import IdentificationError
    from agb_identification.pipeline import identify_stream
    from agb_plant_sim.plant import PlantSimulation

    if args.bag is not None:
        return run_bag(args)
    speeds = _speeds(args.rpm)
    plant_params = load("agb_plant_sim:plant", args.overrides)
    idp = load("agb_identification:identification", args.id_overrides)
    sim = PlantSimulation(plant_params)
    if not hasattr(sim.plant, "speeds_rpm"):
        raise UserError("agb identify compares with the FE modal analysis: needs model=fe_linear")
    grid = sim.plant.speeds_rpm
    for rpm in speeds:
        if np.min(np.abs(grid - rpm)) > 1e-9:
            raise UserError(f"{rpm:g} rpm is not on the plant's speed grid ({grid[1] - grid[0]:g} rpm "
                            f"steps to {grid[-1]:g}): the FE comparison needs the exact grid model")
    h, r, gap, opts = _options(idp, sim.clearance)
    dt_cfg = r.get_any("sample_time", None)
    if dt_cfg is not None and abs(float(dt_cfg) - sim.dt) > 1e-12:
        raise UserError(f"record.sample_time {dt_cfg} differs from the plant's step.dt {sim.dt}")
    window = r.float("window", positive=True)
    peak, duration = h.float("peak", positive=True), h.float("duration", positive=True)

    rows, runs, bags = [], [], []
    for rpm in speeds:
        s = impact_test(sim, rpm, peak=peak, duration=duration, settle=r.float("settle", nonnegative=True),
                        reference=r.float("reference", positive=True), window=window,
                        rest=r.float("rest", nonnegative=True))
        if args.save_bag is not None:
            from agb_tools.impact_bag import write_impact_bag
            bags.append(str(write_impact_bag(args.save_bag / f"impact_{rpm:g}rpm", s, overwrite=True)))
        try:
            res = identify_stream(s["y"], s["angle"], s["omega"], s["force"], s["dt"], window=window,
                                  gap=gap, **opts)
        except IdentificationError as exc:
            raise UserError(f"{rpm:g} rpm: {exc}") from None
        jr = None
        if s["journal"] is not None:
            j = s["journal"]
            n_ref = s["onsets"][0]
            jr = float(np.max(np.hypot(*(j[n_ref:] - j[:n_ref].mean(0)).T)))
        row = _row(rpm, res, plant_modes(sim, rpm), gap)
        row.update(journal_peak_um=None if jr is None else jr * 1e6, touchdown=s["touchdown"])
        rows.append(row)
        runs.append((rpm, res))
    head = (f"grey-box 2-DOF identification (PEM), plant {sim.model_name}, hammer half-sine "
            f"{peak:g} N / {duration * 1e3:g} ms, window {window:g} s, Ts {sim.dt * 1e3:g} ms")
    figures = [] if args.no_plot else [str(_plot(args.out, runs, sim.dt))]
    data = {"plant": sim.model_name, "hammer": {"peak": peak, "duration": duration},
            "window": window, "speeds": rows}
    if bags:
        data["bags"] = bags
    return Result(data, "\n".join(_lines(head, rows) + [f"bag: {b}" for b in bags]), figures)


def _row(rpm, res, fe, gap) -> dict:
    """One speed's identified modes, with the FE model's (``fe`` None: no reference)."""
    fit = res.fit
    modes = []
    for i in range(len(fit.freq_hz)):
        m = {"mode": i + 1, "whirl": fit.whirl[i] or "planar", "whirl_ratio": float(fit.whirl_ratio[i]),
             "freq_hz": float(fit.freq_hz[i]), "zeta": float(fit.zeta[i]),
             "fe_freq_hz": None, "fe_zeta": None, "fe_whirl": None, "fe_whirl_ratio": None,
             "freq_error_pct": None, "zeta_error_pct": None}
        if fe is not None:
            fe_f, fe_z = float(fe.freq_hz[i]), float(fe.zeta[i])
            m.update(fe_freq_hz=fe_f, fe_zeta=fe_z, fe_whirl=fe.direction[i], fe_whirl_ratio=float(fe.whirl[i]),
                     freq_error_pct=100 * (fit.freq_hz[i] / fe_f - 1), zeta_error_pct=100 * (fit.zeta[i] / fe_z - 1))
        modes.append(m)
    return {"rpm": rpm, "modes": modes, "fit_percent": fit.fit_quality,
            "fit_per_record": fit.fit_percent, "iterations": fit.iterations, "nfev": fit.nfev,
            "converged": fit.converged, "seconds": fit.seconds, "message": fit.message,
            "initial_guess": fit.initial["modes"], "M": fit.M, "C": fit.C, "K": fit.K,
            "disc_peak_um": [c.peak * 1e6 for c in res.checks], "gap_um": gap * 1e6,
            "journal_peak_um": None, "amplitude_ok": all(c.ok for c in res.checks), "warnings": res.warnings,
            "fe_second_pair_hz": [float(v) for v in fe.freq_hz[2:4]] if fe is not None else None,
            "touchdown": None}


def _lines(head: str, rows: list) -> list[str]:
    lines = [head, f"{'rpm':>6} {'mode':>4} {'whirl':>9} {'fn id':>9} {'fn FE':>9} {'err':>7} "
                   f"{'zeta id':>8} {'zeta FE':>8} {'err':>7} {'fit':>6} {'it':>3} {'ms':>5}"]
    for row in rows:
        for m in row["modes"]:
            fe = m["fe_freq_hz"] is not None
            lines.append(f"{row['rpm']:6.0f} {m['mode']:4d} {m['whirl']:>9} {m['freq_hz']:9.2f} "
                         + (f"{m['fe_freq_hz']:9.2f} {m['freq_error_pct']:6.2f}% " if fe else f"{'-':>9} {'-':>7} ")
                         + f"{m['zeta']:8.4f} "
                         + (f"{m['fe_zeta']:8.4f} {m['zeta_error_pct']:6.1f}% " if fe else f"{'-':>8} {'-':>7} ")
                         + f"{row['fit_percent']:5.1f}% {row['iterations']:3d} {1e3 * row['seconds']:5.0f}")
    lines.append("fn = Im(lambda)/2pi, zeta = -Re(lambda)/|lambda| (thesis eqs. 3.11-3.12); FE: rotor.modal "
                 "with the plant's bearing K, D at that speed")
    for row in rows:
        amp = ", ".join(f"{v:.2f}" for v in row["disc_peak_um"])
        jtxt = "" if row["journal_peak_um"] is None else f", journal {row['journal_peak_um']:.2f} um"
        fe2 = ("" if row["fe_second_pair_hz"] is None else
               f"; FE second pair {', '.join(f'{v:.1f}' for v in row['fe_second_pair_hz'])} Hz not in the 2-DOF model")
        lines.append(f"  {row['rpm']:g} rpm: peak disc response {amp} um{jtxt} (30 % of the "
                     f"{row['gap_um']:.1f} um gap = {0.3 * row['gap_um']:.2f} um){fe2}")
        for w in row["warnings"]:
            lines.append(f"  warning: {w}")
    return lines


def run_bag(args) -> Result:
    """``agb identify --bag PATH``: the identification of a recorded hammer test."""
    from agb_identification.experiment import plant_modes
    from agb_identification.grey_box import IdentificationError
    from agb_identification.pipeline import identify_stream
    from agb_plant_sim.plant import PlantSimulation
    from agb_tools.bag import BagError
    from agb_tools.impact_bag import half_sine_force, onsets_from_response, read_impact_stream, refine_onsets

    idp = load("agb_identification:identification", args.id_overrides)
    plant_params = load("agb_plant_sim:plant", args.overrides)
    sim = PlantSimulation(plant_params)
    h, r, gap, opts = _options(idp, sim.clearance)
    window = r.float("window", positive=True)
    peak, duration = h.float("peak", positive=True), h.float("duration", positive=True)
    dt_cfg = r.get_any("sample_time", None)
    try:
        st = read_impact_stream(args.bag, args.namespace, dt=None if dt_cfg is None else float(dt_cfg),
                                speed_tolerance=opts["speed_tolerance"])
    except BagError as exc:
        raise UserError(str(exc)) from None
    n = st.y.shape[0]
    notes = list(st.notes)

    def fit(force):
        return identify_stream(st.y, st.angle, st.omega, force, st.dt, window=window, gap=gap, **opts)

    try:
        if st.force is not None and np.any(st.force):
            res = fit(st.force)
            onset_how = "force"
        else:
            notes.append("no impact force in the bag: onsets found in the response; force assumed "
                         f"to be the {peak:g} N / {duration * 1e3:g} ms half-sine of identification.yaml "
                         "(masses scale with the true force; frequencies and damping do not)")
            ons, axes, signs, info = onsets_from_response(
                st.y, st.angle, st.omega, st.dt, reference=r.float("reference", positive=True),
                threshold=opts["onset_threshold"], duration=duration)
            if not ons:
                raise UserError(f"{args.bag}: no impact found in the response")
            ons, res = refine_onsets(fit, ons, axes, signs, n, peak, duration, st.dt)
            if res is None:
                res = fit(half_sine_force(n, ons, axes, signs, peak, duration, st.dt))
            onset_how = "response"
            notes.append(f"impact onsets at samples {ons} ({', '.join('XY'[a] for a in axes)}), "
                         f"residual noise {info['sigma_m'] * 1e9:.1f} nm, threshold {info['threshold_m'] * 1e6:.3f} um")
    except IdentificationError as exc:
        raise UserError(f"{args.bag}: {exc}") from None
    rpm = float(res.omega) * 30 / math.pi
    fe = None
    grid = getattr(sim.plant, "speeds_rpm", None)
    if grid is not None and np.min(np.abs(grid - rpm)) <= 1e-6 * max(rpm, 1.0):
        fe = plant_modes(sim, float(grid[np.argmin(np.abs(grid - rpm))]))
    else:
        notes.append(f"{rpm:.1f} rpm is not a speed of the plant model's grid: no FE reference")
    row = _row(rpm, res, fe, gap)
    row.update(onsets_from=onset_how, samples=n, first_step=int(st.steps[0]), namespace=st.namespace)
    head = (f"grey-box 2-DOF identification (PEM) from bag {args.bag} ({n} samples, steps {st.steps[0]}.."
            f"{st.steps[-1]}, onsets from the {onset_how}), window {window:g} s, Ts {st.dt * 1e3:g} ms"
            + ("" if fe is None else f"; FE reference: plant {sim.model_name}"))
    figures = [] if args.no_plot else [str(_plot(args.out, [(rpm, res)], st.dt))]
    lines = _lines(head, [row]) + [f"  note: {t}" for t in notes]
    return Result({"bag": str(args.bag), "plant": sim.model_name if fe is not None else None,
                   "hammer": {"peak": peak, "duration": duration} if onset_how == "response" else None,
                   "window": window, "onsets_from": onset_how, "notes": notes, "speeds": [row]},
                  "\n".join(lines), figures)


def _plot(out, runs, dt):
    from agb_tools.plotting import pyplot
    plt = pyplot()

    out.mkdir(parents=True, exist_ok=True)
    path = out / "identify_impacts.png"
    nrow = 2 * len(runs)
    fig, axes = plt.subplots(nrow, 2, figsize=(10, 2.3 * nrow), squeeze=False, sharex=True)
    for i, (rpm, res) in enumerate(runs):
        for j, (rec, sim_y) in enumerate(zip(res.records, res.fit.simulated)):
            t = np.arange(rec.response.shape[0]) * dt * 1e3
            for c, name in ((0, "X (vertical)"), (1, "Y (horizontal)")):
                ax = axes[2 * i + j, c]
                ax.plot(t, rec.response[:, c] * 1e6, color="k", lw=1.0, label="measured (simulated rig)")
                ax.plot(t, sim_y[:, c] * 1e6, "--", color="C3", lw=1.0, label="identified 2-DOF model")
                fp = res.fit.fit_percent[j][c]
                fit_txt = f"fit {fp:.1f} %" if math.isfinite(fp) else "no response"
                ax.set_title(f"{rpm:g} rpm, {rec.label} impact: {name}, {fit_txt}", fontsize=8)
                ax.set_ylabel("µm", fontsize=8)
                ax.tick_params(labelsize=7)
                ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("Time after impact [ms]", fontsize=8)
    fig.suptitle("Impact responses, measured vs identified model (cf. J2 Figs. 7-8)", fontsize=10)
    save_figure(fig, path, dpi=110)
    return path

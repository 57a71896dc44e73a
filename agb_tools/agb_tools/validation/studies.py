"""The model side of the scoreboard: one function per thesis experiment, each
returning named quantities (SI unless the name says otherwise) and, under
``"curves"``, the data of its figure.

Parameter values come from ``params.load()``, i.e. the active calibration set
(``AGB_CALIBRATION``) plus the explicit ``KEY=VALUE`` overrides given to
:func:`using` (per file: ``{"bearing": [...], "rotor": [...]}``); the fit in
:mod:`.calibrate` uses the latter on top of the nominal set.

Operating points are the thesis' (quoted per function with the line numbers of
``shared/seed/pierart-2016-active-gas-bearings-thesis.txt``). Supply pressures
are absolute (bearing.yaml), X is vertical down, Y horizontal.
"""
from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import brentq

RPM = math.pi / 30
ONE = ["injection.injectors.top.open=false", "injection.injectors.left.open=false",
       "injection.injectors.right.open=false"]
_OV: dict = {}


@contextlib.contextmanager
def using(overrides: dict | None):
    """Evaluate studies with these per-file overrides (on top of the active calibration)."""
    global _OV
    old, _OV = _OV, dict(overrides or {})
    try:
        yield
    finally:
        _OV = old


def _bearing(*extra):
    from agb_plant_sim.bearing import GasBearing
    return GasBearing(overrides=list(_OV.get("bearing", [])) + list(extra))


def _rig():
    from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load
    m = build_rig(overrides=list(_OV.get("rotor", [])) or None)
    return m, gas_bearing_static_load(m)


def _film(gb, W, rpm, volts):
    om = rpm * RPM
    q = gb.equilibrium(load_x=W, omega=om, voltages=volts)
    return gb.coefficients(q.eX, q.eY, om, voltages=volts), q


def _modes(model, rpm, c, n=2):
    from agb_plant_sim.rotor import modal
    from agb_plant_sim.rotor.rig import with_gas_bearing
    r = modal(model, rpm * RPM, bearings=with_gas_bearing(model, c.K, c.D), n_modes=n)
    return np.asarray(r.freq_hz[:n]), np.asarray(r.zeta[:n]), list(r.direction[:n])


# --------------------------------------------------------------------- J1 (bearing alone)
J1_ONE = ONE + ["injection.profile=annular", "grid.cluster_amp=8", "bearing.clearance=25e-6"]
J1_T3 = {3: (71.1, 64.1, 52.6), 5: (161.4, 147.2, 122.8), 7: (257.0, 236.9, 199.9)}
J1_T4 = {3: (3.43, 1.55, 0.51), 5: (10.2, 4.64, 1.52), 7: (20.6, 9.29, 3.04)}
J1_CFD = {3: (2.08, 1.18, 0.46), 5: (5.43, 3.21, 1.36), 7: (9.98, 6.00, 2.58)}
J1_ECC = (0.2, 0.4, 0.6)


def j1_tables() -> dict:
    """J1 Tables 3-5 (thesis lines 2562-2660): one bottom injector, annular
    profile, the CFD's nominal 25 um, journal toward the injector by 20/40/60 %,
    10 krpm, u = 0. Table 3/4: uncorrected MRE (Cd = 1); Table 5: Cd(Pinj) of
    J1 eq. 13 against the CFD flows. Independent of the rig calibration (the
    J1 CFD fixes its own geometry)."""
    from agb_plant_sim.bearing import GasBearing
    q, curves = {}, {}
    for pb in (3, 5, 7):
        gu = GasBearing(overrides=J1_ONE + ["discharge.model=unity", f"injection.supply_pressure={pb}e5"])
        gp = GasBearing(overrides=J1_ONE + ["discharge.model=pressure", f"injection.supply_pressure={pb}e5"])
        fl, ml, mcl = [], [], []
        for e in J1_ECC:
            s = gu.static(e * gu.h0, 0.0, 10000 * RPM, voltages=0.0)
            fl.append(-s.force[0])
            ml.append(s.injected_total * 1e5)
            mcl.append(gp.static(e * gp.h0, 0.0, 10000 * RPM, voltages=0.0).injected_total * 1e5)
        f, m, mc = map(np.array, (fl, ml, mcl))
        q[f"j1_t3_{pb}bar"] = float(np.max(np.abs(f / np.array(J1_T3[pb]) - 1)))
        q[f"j1_t4_{pb}bar"] = float(np.max(np.abs(m / np.array(J1_T4[pb]) - 1)))
        q[f"j1_t5_{pb}bar"] = float(np.max(np.abs(mc / np.array(J1_CFD[pb]) - 1)))
        curves[pb] = {"force": f, "flow": m, "flow_cd": mc}
    q["j1_t5_max"] = max(q[f"j1_t5_{pb}bar"] for pb in (3, 5, 7))
    return {**q, "curves": {"j1": curves}}


def cd_fig33() -> dict:
    """Thesis Fig. 3.3 (lines 1316-1351): Cd(e/h, u) of eq. 3.8 for 0, 5, 9 V
    over e/h = -0.5..0.5, with agb's normalisation (e/h in percent)."""
    from agb_plant_sim.bearing.injection import cd_eu
    e = np.linspace(-50.0, 50.0, 41)
    cd = {u: np.array([cd_eu(x, u / 10.0)[0] for x in e]) for u in (0.0, 5.0, 9.0)}
    return {"cd_max": float(max(c.max() for c in cd.values())),
            "cd_min_9v": float(cd[9.0].min()),
            "curves": {"cd": {"e_over_h": e / 100, **{f"{u:g}V": c for u, c in cd.items()}}}}


# ---------------------------------------------------------------- static equilibrium
def equilibrium_fig41() -> dict:
    """Thesis Fig. 4.1 = J1 Fig. 18 (lines 1672-1699, 2666-2685): journal vertical
    position, ONE bottom injector (J1's experiments: "the vertical injector in
    the bottom of the housing", line 2686), Cd = 0.0097 (J1's best), annular,
    0 V, 4 / 6 / 8 bar, 200-4000 rpm; and J1 Fig. 17 (0 rpm, 3-8 bar). Position
    positive UP (the figure's ordinate), um."""
    _, W = _rig()
    base = ONE + ["discharge.model=constant", "injection.profile=annular", "grid.n_theta=64", "grid.n_z=16"]
    q, curves = {}, {}
    speeds = (200.0, 1000.0, 2000.0, 3000.0, 4000.0)
    for pb in (4, 6, 8):
        gb = _bearing(*base, f"injection.supply_pressure={pb}e5")
        up = np.array([-gb.equilibrium(W, 0.0, r * RPM, voltages=0.0).eX for r in speeds]) * 1e6
        q[f"fig41_{pb}bar_min_um"], q[f"fig41_{pb}bar_max_um"] = float(up.min()), float(up.max())
        curves[pb] = up
    q["fig41_order"] = float(np.min(np.minimum(curves[6] - curves[4], curves[8] - curves[6])))
    ps = (3, 4, 5, 6, 7, 8)
    up0 = np.array([-_bearing(*base, f"injection.supply_pressure={pb}e5").equilibrium(W, 0.0, 0.0, voltages=0.0).eX
                    for pb in ps]) * 1e6
    q["fig17_min_step_um"] = float(np.min(np.diff(up0)))
    return {**q, "curves": {"fig41": {"rpm": np.array(speeds), **{f"{k}bar": v for k, v in curves.items()}},
                            "fig17": {"bar": np.array(ps), "up_um": up0}}}


# ------------------------------------------------------------------- modal, 7 bar
def modal_7bar() -> dict:
    """Four injectors, 7 bar: thesis Fig. 4.2 = J3 Fig. 6 (5 V, 2-5 krpm, lines
    1700-1737), J2 Figs. 9-10 (0 V case, lines 3214-3315), voltage trends (lines
    1747-1777, 3398-3443); one bottom injector (J2 case A, "only bottom injector
    open", line 3086), 5 V; one-vs-four damping (lines 1763-1766, 2810-2812);
    B* at 0 rpm, 5 V (J3 sec. 4.3, lines 3975-3995)."""
    model, W = _rig()
    q, curves = {}, {}
    speeds = (2000.0, 3500.0, 5000.0)
    gb = _bearing("injection.supply_pressure=7.0e5")
    for v in (0.0, 5.0, 7.0):
        fl, zl = [], []
        for rpm in speeds if v != 7.0 else (3000.0,):
            c, _ = _film(gb, W, rpm, v)
            f, z, _ = _modes(model, rpm, c)
            fl.append(f); zl.append(z)
        fs, zs = np.array(fl), np.array(zl)
        curves[f"four_{v:g}V"] = {"rpm": np.array(speeds if v != 7.0 else (3000.0,)), "f": fs, "zeta": zs}
        tag = f"{v:g}v"
        q[f"m7_{tag}_fb_min"], q[f"m7_{tag}_fb_max"] = float(fs[:, 0].min()), float(fs[:, 0].max())
        q[f"m7_{tag}_ff_min"], q[f"m7_{tag}_ff_max"] = float(fs[:, 1].min()), float(fs[:, 1].max())
        q[f"m7_{tag}_z_min"], q[f"m7_{tag}_z_max"] = float(zs.min()), float(zs.max())
        q[f"m7_{tag}_zb_min"], q[f"m7_{tag}_zb_max"] = float(zs[:, 0].min()), float(zs[:, 0].max())
        q[f"m7_{tag}_zf_min"], q[f"m7_{tag}_zf_max"] = float(zs[:, 1].min()), float(zs[:, 1].max())
    # trends at 3 krpm, 0 / 5 / 7 V
    tr = []
    for v in (0.0, 5.0, 7.0):
        c, _ = _film(gb, W, 3000.0, v)
        tr.append(_modes(model, 3000.0, c))
    fF = [t[0][1] for t in tr]
    z1 = [t[1][0] for t in tr]
    q["trend_ff_drop_hz"] = float(min(fF[0] - fF[1], fF[1] - fF[2]))
    q["trend_z1_rise"] = float(min(z1[1] - z1[0], z1[2] - z1[1]))
    # one bottom injector, 5 V, 2-5 krpm
    g1 = _bearing("injection.supply_pressure=7.0e5", *ONE)
    fl, zl = [], []
    for rpm in speeds:
        c, _ = _film(g1, W, rpm, 5.0)
        f, z, _ = _modes(model, rpm, c)
        fl.append(f); zl.append(z)
    fs, zs = np.array(fl), np.array(zl)
    curves["one_5V"] = {"rpm": np.array(speeds), "f": fs, "zeta": zs}
    q["one_fb_min"], q["one_fb_max"] = float(fs[:, 0].min()), float(fs[:, 0].max())
    q["one_ff_min"], q["one_ff_max"] = float(fs[:, 1].min()), float(fs[:, 1].max())
    q["one_zb_min"], q["one_zb_max"] = float(zs[:, 0].min()), float(zs[:, 0].max())
    # one vs four at 3 krpm, 5 V: first-mode damping ratio
    c1, _ = _film(g1, W, 3000.0, 5.0)
    c4, _ = _film(gb, W, 3000.0, 5.0)
    q["one_vs_four_zeta1"] = float(_modes(model, 3000.0, c1)[1][0] / _modes(model, 3000.0, c4)[1][0])
    # B* at 0 rpm, 5 V, referred to the journal (with a flexible housing, the
    # force the journal feels per volt is the film's B* through the support)
    c0, _ = _film(gb, W, 0.0, 5.0)
    B = _journal_bstar(model, c0)
    q["bxx"], q["byy"] = float(B[0, 0]), float(B[1, 1])
    q["bcross_ratio"] = float(max(abs(B[0, 1]) / B[0, 0], abs(B[1, 0]) / B[1, 1]))
    # J2's theoretical four frequencies (example case: 7 bar, 0 V, 3 krpm, lines 3126-3128, 3399-3401)
    c, _ = _film(gb, W, 3000.0, 0.0)
    f4, _, _ = _modes(model, 3000.0, c, n=4)
    for i, k in enumerate(("j2_w1", "j2_w2", "j2_w3", "j2_w4")):
        q[k] = float(f4[i])
    return {**q, "curves": {"modal7": curves}}


def _journal_bstar(model, c):
    """Static valve sensitivity seen by the journal: the film's B* in series with
    the housing support (quasi-static, w -> 0); the film's own B* if rigid."""
    from agb_plant_sim.rotor.bearing_support import condensed_impedance
    for s in model.supports:
        if s.bearing == "gas":
            return np.real(condensed_impedance(c.K, c.D, s, 0.0, c.B)[1])
    return c.B


def bending_759() -> dict:
    """Shaft + disc first bending frequency 759 Hz (J1 line 2337; read as both
    bearing locations pinned, rotor.yaml)."""
    from agb_plant_sim.rotor.modal import undamped_frequencies
    model, _ = _rig()
    g, b = model.meta["gas_bearing_node"], model.meta["ball_bearing_node"]
    f = undamped_frequencies(model, fixed_dofs=[4 * g, 4 * g + 1, 4 * b, 4 * b + 1]
                             + list(range(4 * model.n_nodes, model.ndof)))
    return {"bending_hz": float(f[2])}


# ------------------------------------------------------------------- J4, 4 bar
def j4_open_loop() -> dict:
    """J4 (4 bar, 5 V, four injectors): the 1X critical speeds (between 7,000
    and 8,000 rpm, lines 4597, 1910) and the natural frequencies seen at
    11,000 rpm without control (130 and 150 Hz, J4 Fig. 12, lines 4791-4794)."""
    model, W = _rig()
    gb = _bearing("injection.supply_pressure=4.0e5")
    speeds = np.arange(5000.0, 12001.0, 1000.0)
    tab = [_film(gb, W, s, 5.0)[0] for s in speeds]
    Ks, Ds = np.array([c.K for c in tab]), np.array([c.D for c in tab])

    def kd(rpm):
        K = np.array([[np.interp(rpm, speeds, Ks[:, a, b]) for b in (0, 1)] for a in (0, 1)])
        D = np.array([[np.interp(rpm, speeds, Ds[:, a, b]) for b in (0, 1)] for a in (0, 1)])
        return K, D

    def g(rpm, i):
        from agb_plant_sim.rotor import modal
        from agb_plant_sim.rotor.rig import with_gas_bearing
        K, D = kd(rpm)
        r = modal(model, rpm * RPM, bearings=with_gas_bearing(model, K, D), n_modes=2)
        return r.freq_hz[i] - rpm / 60.0

    crit = []
    for i in (0, 1):
        v = [g(s, i) for s in speeds]
        roots = [brentq(g, speeds[k], speeds[k + 1], args=(i,), xtol=1.0)
                 for k in range(len(speeds) - 1) if v[k] * v[k + 1] < 0]
        crit.append(roots[0] if roots else float("nan"))
    i11 = int(np.argmin(np.abs(speeds - 11000.0)))
    f11, z11, _ = _modes(model, 11000.0, tab[i11])
    f8, z8, d8 = _modes(model, 8000.0, tab[int(np.argmin(np.abs(speeds - 8000.0)))])
    return {"crit_b_rpm": float(crit[0]), "crit_f_rpm": float(crit[1]),
            "f11_b_hz": float(f11[0]), "f11_f_hz": float(f11[1]),
            "f8_b_hz": float(f8[0]), "f8_f_hz": float(f8[1]), "z8_b": float(z8[0]), "z8_f": float(z8[1])}


# ------------------------------------------------------------------ controllers
def dominant_pair(Md, Ed, Cd, ts, fmax_hz: float = 400.0):
    """The two oscillating poles (s-plane, Im > 0, 5 Hz .. ``fmax_hz``) of the
    discrete loop ``Md`` that dominate the disc response to a disc force, the
    modes a hammer test at the disc identifies (J2/J4): largest modal peak
    gain ||C v_i|| |w_i E| / (1 - |z_i|), with V the right eigenvectors of Md,
    W = V^-1; ``Ed``, ``Cd`` act on the first (plant) states."""
    lam, V = np.linalg.eig(Md)
    W = np.linalg.inv(V)
    n = Ed.shape[0]
    Cv = Cd @ V[:n]
    wE = W[:, :n] @ Ed
    s = np.log(lam.astype(complex)) / ts
    gain = np.linalg.norm(Cv, axis=0) * np.linalg.norm(wE, axis=1) / np.maximum(1 - np.abs(lam), 1e-12)
    ok = (s.imag > 2 * math.pi * 5.0) & (s.imag < 2 * math.pi * fmax_hz)
    idx = np.nonzero(ok)[0]
    idx = idx[np.argsort(-gain[idx])][:2]
    return s[idx[np.argsort(s[idx].imag)]]


#: [1/s] a closed-loop pole grows only if Re s exceeds this: the FE shaft modes above 1.2 kHz carry no
#: structural damping in this model (thesis sec. 3.2: neglected; zeta ~ 1e-4 from the gyroscopic/bearing
#: coupling alone), and a loop moves their Re s by < 0.5 1/s either way, less than any structural damping
#: of a steel rotor removes (zeta_s omega >= 1 1/s for zeta_s >= 1e-4 at >= 1.6 kHz). A real divergence
#: (static, spill-over) grows at 20-1000 1/s here.
GROWTH_FLOOR = 1.0


def loop_growth_rate(M, open_loop, ts) -> float:
    """Largest Re s [1/s] of the closed-loop matrix ``M`` among the poles the
    loop moves (poles equal to an open-loop one within 1e-9 are the FE model's
    untouched undamped modes) and outside |s| < 1 1/s (the integral action's
    slow drift, controller.yaml: J4's Ki has the sign of Kp). Unstable when
    above :data:`GROWTH_FLOOR`."""
    cl = np.linalg.eigvals(M)
    moved = np.array([np.abs(open_loop - z).min() > 1e-9 for z in cl])
    z = cl[moved]
    z = z[np.abs(z) > 0]
    s = np.log(z.astype(complex)) / ts
    return float(s.real[np.abs(s) >= 1.0].max())


def _pid_gains(cp, section):
    return dict(kp=cp.floats(f"{section}.kp", 2), ki=cp.floats(f"{section}.ki", 2), kd=cp.floats(f"{section}.kd", 2),
                cutoff_hz=cp.float(f"{section}.derivative_cutoff"))


def controllers() -> dict:
    """J3 / J4 control results on the simulated plant's linearisation (4 bar, 5 V
    for J4; 7 bar, 2 krpm for J3), sampled at Ts = 0.2 ms as the loop runs,
    with the gains of controller.yaml (J4 as printed; J3 negated, see there):

    * J4 Fig. 4 root locus (lines 4416-4428): Kp 0 .. -4e6 V/m (Kd = 0),
      Kd 0 .. 250 V s/m (Kp = 0), first two roots, design model at 8 krpm;
    * damping growth with PID / LQR at 7,000 rpm, the under-critical case
      ("more than 6 times", lines 4800-4802), first two closed-loop pairs;
    * J4 Fig. 6 (0 rpm, lines 4560-4571): FRF peak to a disc force, X and Y;
    * J3 (7 bar, 2 krpm, lines 3999-4022): P sweep 0 .. 2e5 V/m (J3 sign) peak
      and frequency of the horizontal FRF; J3's -2e5 V/m unstable;
    * stability of each loop at the operating points above (largest |z| of
      the moved poles, :func:`loop_growth`). A damping ratio or an FRF of
      an UNSTABLE loop is not a measurement (the rig would diverge): those
      quantities are NaN (the row fails) and the ``*_growth`` [1/s] say why.

    ``pid_retuned`` (controller.yaml; NOT the thesis' gains) is evaluated
    like J4's PID for the scoreboard's non-thesis rows (split "retuned").
    """
    from agb_common.params import load
    from agb_controller.design_model import design_model, full_model, modal_frequencies, zoh
    from agb_controller.frf import closed_loop_frf, lqr_controller_tf, p_controller_tf, pid_controller_tf
    from agb_controller.lqr import design_from_params, full_closed_loop_matrix
    from agb_controller.root_locus import first_modes, pd_matrix, pid_discrete_matrix

    cp = load("agb_controller:controller")
    ts = cp.float("sample_time")
    pids = {"pid": _pid_gains(cp, "pid"), "pid_retuned": _pid_gains(cp, "pid_retuned")}
    q, curves = {}, {}
    # root locus (continuous, reduced design model as J4 Fig. 4)
    dm = design_model(8000.0, ts)
    kps = np.linspace(0.0, -4.0e6, 81)
    stable, zeta1 = [], []
    for kp in kps:
        lam = np.linalg.eigvals(pd_matrix(dm.Ar, dm.Br, dm.Cr, kp, 0.0))
        stable.append(bool(lam.real.max() < 0))
        fm_ = first_modes(lam, 2)
        zeta1.append(modal_frequencies(fm_)[1] if len(fm_) == 2 else np.array([np.nan, np.nan]))
    stable_a = np.array(stable)
    q["rl_kp_stable_fraction"] = float(stable_a.mean())
    bad = np.nonzero(~stable_a)[0]
    q["rl_kp_first_unstable"] = float(kps[bad[0]]) if len(bad) else 0.0
    kds = np.linspace(0.0, 250.0, 26)
    zk = np.array([modal_frequencies(first_modes(np.linalg.eigvals(pd_matrix(dm.Ar, dm.Br, dm.Cr, 0.0, kd)), 2))[1]
                   for kd in kds])
    q["rl_kd_min_dzeta"] = float(np.min(np.diff(zk, axis=0)))
    f_small = [modal_frequencies(first_modes(np.linalg.eigvals(pd_matrix(dm.Ar, dm.Br, dm.Cr, kp, 0.0)), 2))[0]
               for kp in (0.0, -0.1e6)]
    q["rl_kp_softens_hz"] = float(np.min(f_small[0] - f_small[1]) / (2 * math.pi))
    curves["rootlocus"] = {"kp": kps, "stable": stable_a.astype(float), "zeta": np.array(zeta1)}
    # damping growth at 7,000 rpm, full model, sampled-data loop; J4 Fig. 6 at 0 rpm
    lqr = design_from_params(cp)
    stab: dict[str, list[float]] = {k: [] for k in ("pid", "pid_retuned", "lqr")}
    fm = full_model(7000.0)
    FG = zoh(fm.A, np.hstack([fm.B, fm.E]), ts)
    Fd, Gd, Ed = FG[0], FG[1][:, :2], FG[1][:, 2:]
    ol = np.linalg.eigvals(Fd)
    z_ol = dominant_pair(Fd, Ed, fm.C, ts)
    zo = modal_frequencies(z_ol)[1]
    q["zeta_ol_7k"] = float(np.min(zo))
    poles = {"open": z_ol}
    loops = {k: pid_discrete_matrix(Fd, Gd, fm.C, g["kp"], g["ki"], g["kd"], g["cutoff_hz"], ts)
             for k, g in pids.items()}
    loops["lqr"] = full_closed_loop_matrix(lqr, Fd, Gd, fm.C)
    for k, M in loops.items():
        zabs = loop_growth_rate(M, ol, ts)
        stab[k].append(zabs)
        q[f"{k}_7k_growth"] = zabs
        zp = dominant_pair(M, Ed, fm.C, ts)
        poles[k] = zp
        zc = modal_frequencies(zp)[1]
        ok = zabs < GROWTH_FLOOR
        q[f"zeta_ratio_{k}_7k"] = float(np.min(zc / zo)) if ok else float("nan")
        q[f"zeta_{k}_7k"] = float(np.min(zc))
        q[f"f_{k}_7k_min_hz"] = float(np.min(np.abs(zp.imag)) / (2 * math.pi))
    curves["poles_7k"] = poles
    # J4 Fig. 6: FRF at 0 rpm to a disc force (4 bar, the plant's pressure)
    fm0 = full_model(0.0)
    F0, G0 = zoh(fm0.A, fm0.B, ts)
    ol0 = np.linalg.eigvals(F0)
    for k, g in pids.items():
        stab[k].append(loop_growth_rate(pid_discrete_matrix(F0, G0, fm0.C, g["kp"], g["ki"], g["kd"],
                                                          g["cutoff_hz"], ts), ol0, ts))
    stab["lqr"].append(loop_growth_rate(full_closed_loop_matrix(lqr, F0, G0, fm0.C), ol0, ts))
    for k, v in stab.items():
        q[f"{k}_0rpm_growth"] = v[1]
        q[f"{k}_growth"] = float(max(v))
    f = np.linspace(20.0, 300.0, 561)
    def pid_law(g: dict[str, Any]) -> Callable[[complex], Any]:
        return lambda z: pid_controller_tf(z, g["kp"], g["ki"], g["kd"], g["cutoff_hz"], ts)

    laws = {k: pid_law(g) for k, g in pids.items()}
    laws["lqr"] = lambda z: lqr_controller_tf(z, lqr)
    H = {"open": closed_loop_frf(0.0, f, None, ts=ts)["H"]}
    H.update({k: closed_loop_frf(0.0, f, law, ts=ts)["H"] for k, law in laws.items()})
    pk = {k: np.array([np.abs(h[:, 0, 0]).max(), np.abs(h[:, 1, 1]).max()]) for k, h in H.items()}
    for k in laws:
        ok = q[f"{k}_0rpm_growth"] < GROWTH_FLOOR
        q[f"fig6_{k}_x_ratio"] = float(pk[k][0] / pk["open"][0]) if ok else float("nan")
        q[f"fig6_{k}_y_ratio"] = float(pk[k][1] / pk["open"][1]) if ok else float("nan")
    curves["fig6"] = {"f": f, **{k: np.stack([np.abs(h[:, 0, 0]), np.abs(h[:, 1, 1])]) for k, h in H.items()}}
    # J3: 7 bar, 2 krpm, P sweep on the horizontal FRF (J3 sign: + softens; agb sign = -J3)
    from agb_common.params import load as _load
    pp7 = _load("agb_plant_sim:plant", ["fe_linear.bearing_overrides=['injection.supply_pressure=7.0e5']"])
    cut = cp.float("p.cutoff")
    f3 = np.linspace(30.0, 300.0, 541)
    fm3 = full_model(2000.0, pp7)
    F3, G3 = zoh(fm3.A, fm3.B, ts)
    ol3 = np.linalg.eigvals(F3)
    peaks, fpk, zs3 = [], [], []
    for kp_j3 in (0.0, 0.5e5, 1.0e5, 1.5e5, 2.0e5):
        ctrl = None if kp_j3 == 0 else (lambda z, k=-kp_j3: p_controller_tf(z, [k, k], cut, ts))
        Hy = np.abs(closed_loop_frf(2000.0, f3, ctrl, plant_params=pp7, ts=ts)["H"][:, 1, 1])
        peaks.append(Hy.max()); fpk.append(f3[np.argmax(Hy)])
        if kp_j3:
            zs3.append(loop_growth_rate(pid_discrete_matrix(F3, G3, fm3.C, [-kp_j3, -kp_j3], [0.0, 0.0], [0.0, 0.0],
                                                          cut, ts), ol3, ts))
    q["j3_sweep_growth"] = float(max(zs3))
    ok3 = q["j3_sweep_growth"] < GROWTH_FLOOR
    q["j3_peak_open_mm_per_n"] = float(peaks[0] * 1e3)
    q["j3_peak_min_drop"] = float(np.min(-np.diff(peaks)) / peaks[0]) if ok3 else float("nan")
    q["j3_freq_min_drop_hz"] = float(np.min(-np.diff(fpk))) if ok3 else float("nan")
    M3 = pid_discrete_matrix(F3, G3, fm3.C, [2.0e5, 2.0e5], [0.0, 0.0], [0.0, 0.0], cut, ts)
    q["j3_minus2e5_growth"] = loop_growth_rate(M3, ol3, ts)
    cl = np.linalg.eigvals(M3)
    moved = np.array([np.abs(ol3 - z).min() > 1e-9 for z in cl])     # set aside untouched undamped FE modes
    worst = cl[moved][np.argmax(np.abs(cl[moved]))]
    q["j3_minus2e5_worst_hz"] = float(abs(np.log(complex(worst)).imag) / (2 * math.pi * ts))
    curves["j3"] = {"kp": np.array([0.0, 0.5e5, 1.0e5, 1.5e5, 2.0e5]), "peak": np.array(peaks), "fpk": np.array(fpk)}
    return {**q, "curves": curves}


def closed_loop_time() -> dict:
    """Time-domain runs on the plant core the plant node steps
    (:class:`PlantSimulation`, fe_linear with the piezo valves, unbalance of
    plant.yaml) with the controller cores the controller node runs:

    * 7,000 rpm steady, off / PID / LQR / pid_retuned: 1X amplitude at the disc
      (J4 Fig. 7: "more than 50 %", lines 4572-4580), the last 0.1 s of 0.4 s
      (NaN if the actuator saturated in that window);
    * run-up 1,000 -> 11,000 rpm at 4,000 rpm/s (J4 Fig. 9, lines 4588-4597):
      peak radial disc displacement against the 20 um limit."""
    from agb_common.params import load
    from agb_controller.pid import build_controller
    from agb_plant_sim.plant import PlantSimulation

    pp = load("agb_plant_sim:plant")
    q, curves = {}, {}
    amp = {}
    modes = ("off", "pid", "lqr", "pid_retuned")
    for mode in modes:
        sim = PlantSimulation(pp)
        ctrl = build_controller(mode)
        sim.omega = sim.omega_target = 7000 * RPM
        y = np.zeros(2)
        n = int(0.4 / sim.dt)
        xs, th, sat = [], [], 0
        for k in range(n):
            u = ctrl.update(-y)
            m = sim.step(u)
            y = np.array([m["x"], m["y"]])
            if k >= n - int(0.1 / sim.dt):
                xs.append(y); th.append(sim.angle)
                sat += bool(np.any(ctrl.saturated))
        xa, tha = np.array(xs), np.array(th)
        ph = np.exp(-1j * tha)
        amp[mode] = 2 * np.abs(np.mean(xa * ph[:, None], axis=0))      # 1X amplitude X, Y [m]
        q[f"x1_{mode}_saturated_fraction"] = sat / len(xs)
    for mode in modes[1:]:
        # a 1X amplitude measured against a saturated actuator (the loop on the rail) is not the
        # controller's linear effect J4 reports: NaN, the row fails and the fraction says why
        ok = q[f"x1_{mode}_saturated_fraction"] == 0.0
        q[f"x1_reduction_{mode}"] = float(1 - np.max(amp[mode] / amp["off"])) if ok else float("nan")
    q["x1_off_um"] = float(amp["off"].max() * 1e6)
    limit = pp.float("limits.displacement")
    for mode in modes:
        sim = PlantSimulation(pp)
        ctrl = build_controller(mode)
        sim.omega = sim.omega_target = 1000 * RPM
        sim.set_speed(11000 * RPM, 4000 * RPM)
        y = np.zeros(2)
        rpm_l, peak_l, sat = [], [], 0
        for _ in range(int(2.55 / sim.dt)):
            m = sim.step(ctrl.update(-y))
            sat += bool(np.any(ctrl.saturated))
            y = np.array([m["x"], m["y"]])
            rpm_l.append(sim.omega / RPM); peak_l.append(math.hypot(*y))
        rpm, peak = np.array(rpm_l), np.array(peak_l)
        q[f"runup_{mode}_peak_um"] = float(peak.max() * 1e6)
        q[f"runup_{mode}_peak_rpm"] = float(rpm[np.argmax(peak)])
        q[f"runup_{mode}_saturated_fraction"] = sat / len(rpm)
        idx = np.searchsorted(rpm, np.arange(1000.0, 11001.0, 100.0)).clip(0, len(rpm) - 1)
        env = np.maximum.reduceat(peak, idx) if len(idx) else peak
        curves[mode] = {"rpm": rpm[idx], "peak_um": env * 1e6}
    q["runup_limit_um"] = float(limit * 1e6)
    return {**q, "curves": {"runup": curves}}


def valve_fig29() -> dict:
    """Fig. 2.9 (lines 1012-1050): staircase hysteresis width, % of travel, open
    loop and with the local PD loop."""
    from agb_common.params import load
    from agb_plant_sim.piezo_valve import ValveParams, hysteresis_width, staircase_response
    vp = load("agb_plant_sim:valve")
    prm = ValveParams.from_params(vp)
    step, dwell = vp.float("staircase.step_v"), vp.float("staircase.dwell")
    out = {}
    for cl in (False, True):
        r = staircase_response(prm, closed_loop=cl, step_v=step, dwell=dwell)
        out["hyst_cl_pct" if cl else "hyst_ol_pct"] = 100 * float(hysteresis_width(r["levels"], r["settled"], prm.travel))
    return out


#: study name -> (function, seconds on a quiet machine, calibration-dependent)
STUDIES = {
    "j1_tables": (j1_tables, 4, False),
    "cd_fig33": (cd_fig33, 0.1, False),
    "valve_fig29": (valve_fig29, 1, False),
    "bending_759": (bending_759, 0.1, True),
    "equilibrium_fig41": (equilibrium_fig41, 5, True),
    "modal_7bar": (modal_7bar, 5, True),
    "j4_open_loop": (j4_open_loop, 5, True),
    "controllers": (controllers, 35, True),
    "closed_loop_time": (closed_loop_time, 35, True),
}

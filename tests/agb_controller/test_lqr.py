"""State feedback with observer and integral action (J4 eqs. 21-29): the
design model's reduction, the LQR/observer design, closed-loop stability on
the full FE model, J4's root-locus trends, and a short run-up through the
critical speeds with the core plant (no ROS)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.optimize import linear_sum_assignment

from agb_common.params import load
from agb_controller.design_model import full_model, modal_frequencies, reduction_check, zoh
from agb_controller.lqr import (
    StateFeedbackController,
    augmented,
    closed_loop_matrix,
    design_from_params,
    discrete_to_continuous,
    full_closed_loop_matrix,
)
from agb_controller.pid import MODES, build_controller
from agb_controller.root_locus import first_modes, pd_matrix, root_locus


@pytest.fixture(scope="module")
def design():
    return design_from_params(load("controller"))


def _match(a, b):
    """max |a_i - b_perm(i)| over the best one-to-one pairing."""
    cost = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    r, c = linear_sum_assignment(cost)
    return cost[r, c].max()


def test_reduced_model_keeps_the_first_modes_and_the_response(design):
    dm = design.dm
    chk = reduction_check(dm, freqs_hz=np.linspace(100.0, 160.0, 61))
    # modal truncation: the kept eigenvalues ARE the full model's; only
    # round-off of two eigen-decompositions of the full matrix separates them
    assert chk["lam_reduced"] == pytest.approx(chk["lam_full"], rel=1e-8)
    # and the real companion-form blocks keep them (to round-off of |λ|² ~ 3e6)
    assert _match(np.linalg.eigvals(dm.Ar), np.concatenate([dm.lam, dm.lam.conj()])) < 1e-8 * abs(dm.lam).max()


@pytest.mark.parametrize("housing", [False, True])
def test_truncation_error_is_the_dropped_modes_flexibility(housing):
    """100-160 Hz around the first pair: what the truncation drops is the dropped
    modes' residual flexibility. Rigid housing (the thesis' model, J4 keeps 8
    eigenvalues): the dropped modes start at ~920 Hz, ~0.5 % of the static gain
    (measured DC 0.47 %, max 0.3 % in this band); 2 % leaves room for other
    operating points and is far below the 2x differences between resonant and
    off-resonant response. Calibrated housing (config/calibration.yaml): the
    housing pair (451 / 527 Hz, zeta 0.31 / 0.36) falls outside J4's 8
    eigenvalues and carries 4.0 % (DC 5.2 %) -- the design model J4's method
    gives here; keeping that pair as well (12 states) meets the same 2 %
    (measured 0.7 %, DC 1.0 %)."""
    from agb_controller.design_model import design_model
    pp = load("plant", [] if housing else ["fe_linear.rotor_overrides=['gas_bearing.support.enabled=false']"])
    dm = design_model(8000.0, 2e-4, 6 if housing else 4, plant_params=pp)
    chk = reduction_check(dm, freqs_hz=np.linspace(100.0, 160.0, 61))
    assert chk["rel_error"].max() < 0.02
    assert chk["dc_rel_error"] < 0.02


def test_dlqr_gain_solves_the_discrete_riccati_equation(design):
    Fa, Ga = augmented(design.dm.F, design.dm.G, design.dm.Cr)
    Q, R = design.Q, design.R
    S = solve_discrete_are(Fa, Ga, Q, R)
    Ka = np.linalg.solve(R + Ga.T @ S @ Ga, Ga.T @ S @ Fa)
    # two Riccati solvers (SLICOT via python-control, scipy's): agreement to
    # ~1e-6 relative is round-off for a Q spanning 11 decades (3.9e11 ... 0)
    assert np.linalg.norm(design.S - S) / np.linalg.norm(S) < 1e-6
    assert np.hstack([design.K, -design.Ki]) == pytest.approx(Ka, rel=1e-5, abs=1e-6 * np.abs(Ka).max())


def test_separation_principle_on_the_reduced_model(design):
    ev = np.linalg.eigvals(closed_loop_matrix(design))
    assert np.abs(ev).max() < 1.0
    union = np.concatenate([design.reg_poles, design.obs_poles])
    # block-triangular eq. 27: exactly the union; eigenvalues of nearly
    # coincident observer poles (0.70 ... 0.73, spaced 1e-3) are sensitive, hence 1e-5
    assert _match(ev, union) < 1e-5
    assert _match(design.obs_poles, np.asarray(load("controller").floats("lqr.observer_poles")) **
                  design.observer_speed) < 1e-3


def test_observer_gain_does_not_move_with_round_off(design):
    """With two outputs the observer gain placing the poles is not unique: the one the
    design picks must not depend on round-off (it did: scipy's YT method gave an L 5.8 %
    apart for 1 and 2 OpenBLAS threads, and the lqr run-up's peak moved 3.74 -> 3.88 um).
    F and C perturbed by 1e-13 relative (more than BLAS reorderings do) must give the same
    L to 1e-4 relative (KNV0 here: 1e-5), with the same poles placed to 1e-3 (design_lqr's
    check) and the gain's own pole placement error below 1e-5."""
    from scipy.signal import place_poles

    from agb_controller.lqr import OBSERVER_METHOD
    dm, poles = design.dm, design.obs_poles
    L0 = design.L
    rng = np.random.default_rng(3)
    for _ in range(3):
        F = dm.F * (1 + 1e-13 * rng.standard_normal(dm.F.shape))
        C = dm.Cr * (1 + 1e-13 * rng.standard_normal(dm.Cr.shape))
        with pytest.warns(UserWarning, match="Convergence"):
            L = place_poles(F.T, C.T, poles, method=OBSERVER_METHOD).gain_matrix.T
        assert np.max(np.abs(L - L0)) <= 1e-4 * np.max(np.abs(L0))
        assert _match(np.linalg.eigvals(dm.F - L @ dm.Cr), poles) < 1e-5


@pytest.fixture(scope="module")
def full_spectra(design):
    """Eigenvalues of the full 144-state closed loop (plant + reduced observer +
    integral) and of the open loop at each 1,000 rpm of 0-12,000 rpm."""
    out = {}
    for rpm in np.arange(0.0, 12001.0, 1000.0):
        fm = full_model(rpm)
        Fd, Gd = zoh(fm.A, fm.B, design.dm.ts)
        out[rpm] = (np.linalg.eigvals(full_closed_loop_matrix(design, Fd, Gd, fm.C)),
                    np.linalg.eigvals(Fd))
    return out


def test_full_model_closed_loop_is_stable_over_speed(full_spectra):
    """Designed at 8,000 rpm, applied 0-12,000 rpm (J4 sec. 4). The FE model has
    flexible modes with no damping at all (no structural damping in
    rotor.yaml, a rigid ball bearing): open-loop |z| = 1 to round-off
    (|z| - 1 ~ ±1e-12). The controller cannot move them (neither
    controllable from the film nor observable at the disc), so the test is:
    every closed-loop pole is inside the unit circle by more than 1e-9 (s
    more negative than -5e-6 1/s), unless it is such an untouched open-loop
    pole (equal to one within 1e-9)."""
    for rpm, (cl, ol) in full_spectra.items():
        near = cl[np.abs(cl) > 1 - 1e-9]
        for z in near:
            assert np.abs(ol - z).min() < 1e-9, f"{rpm} rpm: closed-loop pole {z} (|z| = {abs(z)})"
        assert len(near) <= len(ol[np.abs(ol) > 1 - 1e-9])


def test_j4_observer_poles_would_destabilise_the_full_model(design):
    """Why agb slows the observer (controller.yaml lqr.observer_speed): with
    J4's poles as printed the reduced observer spills over into the
    lightly damped flexible modes of the full model."""
    from agb_controller.lqr import design_lqr
    d = design_lqr(design.dm, observer_speed=1.0, state_unit=design.state_unit)
    fm = full_model(8000.0)
    Fd, Gd = zoh(fm.A, fm.B, design.dm.ts)
    assert np.abs(np.linalg.eigvals(full_closed_loop_matrix(d, Fd, Gd, fm.C))).max() > 1.001


@pytest.mark.validation
def test_damping_of_the_first_pair_grows(design):
    """J4: "damping ratios grow more than six times", each mode (both in |lambda|
    order: backward, forward), 6 exactly. Regulator poles on the 8 krpm design
    model of the calibrated rig: 0.062 -> 0.478 (x7.7) and 0.052 -> 0.554
    (x10.7); the sampled full loop at 7,000 rpm: scoreboard row J4-zeta-LQR."""
    _, z0 = modal_frequencies(design.dm.lam[:2])
    lam = first_modes(discrete_to_continuous(design.reg_poles, design.dm.ts), 2)
    _, z1 = modal_frequencies(lam)
    assert np.min(z1 / z0) > 6


def test_root_locus_trends_of_j4_fig4(design):
    """agb convention (e = r - y, B* > 0): more |Kp| (Kp < 0) lowers both natural
    frequencies ("softer"); Kd > 0 raises both damping ratios. On the calibrated
    model B* (4 bar, through the housing) is ~9 N/V against ~3.5 MN/m, so -Kp B*
    exceeds the stiffness near Kp = -0.15e6 V/m and the first roots diverge
    statically (max Re s +1.6 1/s there, -9.9 at -0.125e6): the trends are
    asserted on the stable part 0..-0.1e6 V/m (118 / 126 -> 102 / 100 Hz), and
    J4's range to -4e6 V/m is not stable here (asserted, so it stays known;
    scoreboard row J4-RL-Kp)."""
    rl = root_locus(design.dm, kp_values=np.linspace(0.0, -0.1e6, 11), kd_values=np.linspace(0.0, 250.0, 11))
    wn, _ = modal_frequencies(rl["kp_tracks"])
    assert np.all(np.diff(wn, axis=0) < 0)                 # every step lowers both frequencies
    _, z = modal_frequencies(rl["kd_tracks"])
    assert np.all(np.diff(z, axis=0) > 0)                  # every step adds damping to both
    assert np.all(rl["kp_stable"]) and np.all(rl["kd_stable"])
    for kp in (-0.15e6, -4e6):
        lam = np.linalg.eigvals(pd_matrix(design.dm.Ar, design.dm.Br, design.dm.Cr, kp, 0.0))
        assert lam.real.max() > 0


def test_controller_interface_matches_the_linear_loop(design):
    """The class runs eq. 24-25 exactly: unsaturated, on the reduced plant it
    reproduces the eq. 27 matrix step by step; it clamps to ±5 V and resets."""
    ctrl = build_controller("lqr")
    assert "lqr" in MODES and isinstance(ctrl, StateFeedbackController)
    F, G, C = design.dm.F, design.dm.G, design.dm.Cr
    x = np.zeros(F.shape[0]); x[0] = 1e-6
    h = np.concatenate([x, np.zeros(2), x])                  # [x, zi, x - x̂], x̂ = 0
    M = closed_loop_matrix(design)
    for _ in range(50):
        u = ctrl.update(-(C @ x))                            # r = 0
        x = F @ x + G @ u
        h = M @ h
    assert x == pytest.approx(h[:F.shape[0]], rel=1e-9, abs=1e-18)
    assert not np.any(ctrl.saturated)
    ctrl.update([1e-3, -1e-3])                               # 1 mm error: predictor form, u(k)
    big = ctrl.update([1e-3, -1e-3])                         # uses y up to k-1: far past ±5 V next step
    assert np.all(np.abs(big) <= 5.0) and np.any(ctrl.saturated)
    ctrl.reset()
    assert np.all(ctrl.update([0.0, 0.0]) == 0.0)


def _runup(mode, sim_factory):
    sim = sim_factory()
    ctrl = build_controller(mode)
    sim.omega = sim.omega_target = 6000 * math.pi / 30
    sim.set_speed(11000 * math.pi / 30, 5000 * math.pi / 30)      # 5,000 rpm/s, as test_runup
    y = np.zeros(2)
    peak = 0.0
    for _ in range(int(1.05 / sim.dt)):
        u = ctrl.update(-y)                                         # e = r - y, r = 0
        m = sim.step(u)
        y = np.array([m["x"], m["y"]])
        peak = max(peak, math.hypot(*y))
    assert sim.omega * 30 / math.pi == pytest.approx(11000.0)
    return peak, sim.touchdown


@pytest.fixture(scope="module")
def runup_peaks():
    """Core loop, FE plant with the piezo valves, 6,000 -> 11,000 rpm at 5,000 rpm/s:
    (peak radial disc displacement [m], touchdown) per mode. Calibrated rig
    (`fitted`): off 16.7 um, PID 24.1 um (diverged, uy on the rail; touchdown), LQR 4.0 um;
    limit 20 um (J4 Fig. 9)."""
    from agb_plant_sim.plant import PlantSimulation
    plant = load("plant")

    def make():
        return PlantSimulation(plant)

    return {m: _runup(m, make) for m in ("off", "pid", "lqr")}, plant.float("limits.displacement")


def test_lqr_runs_through_the_critical_speeds(runup_peaks):
    peaks, limit = runup_peaks
    assert peaks["lqr"][0] < limit and not peaks["lqr"][1]
    assert peaks["lqr"][0] < 0.5 * peaks["off"][0]


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="peak 16.7 um without control (no touchdown) vs J4's touchdown past the 20 "
                   "um limit: the housing damper of the calibrated rig damps the first pair to zeta 0.05-0.06 at 4 bar, and the "
                   "assumed 3 g mm unbalance (plant.yaml) does not reach the limit (scoreboard row J4-F9-off)")
def test_without_control_the_disc_passes_the_limit(runup_peaks):
    peaks, limit = runup_peaks
    assert peaks["off"][0] > limit and peaks["off"][1]


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="J4's PID diverges statically in Y on the calibrated rig (KpY B*yy = 2.86 "
                   "MN/m = the horizontal stiffness of film + housing, real pole +183 1/s at 7,000 rpm): the disc "
                   "leaves the limit with uy on the +5 V rail (scoreboard rows J4-PID-stable, J4-F9-PID)")
def test_j4_pid_runs_through_the_critical_speeds(runup_peaks):
    peaks, limit = runup_peaks
    assert peaks["pid"][0] < limit


def test_integral_action_tracks_a_reference_on_the_full_model(design):
    """Sign of the law (u = -K x̂ + Ki zi, zi accumulating e = r - y): with a
    1 um set-point on X the FULL 144-state model at 8,000 rpm (ideal actuator)
    settles on it. Slowest regulator pole |z| = 0.987 (tau ~ 15 ms): 0.4 s is
    ~26 time constants, so 1 % is a loose bound on what is left."""
    fm = full_model(8000.0)
    Fd, Gd = zoh(fm.A, fm.B, design.dm.ts)
    r = np.array([1e-6, 0.0])
    ctrl = StateFeedbackController(design, reference=r)
    z = np.zeros(Fd.shape[0])
    for _ in range(2000):
        y = fm.C @ z
        z = Fd @ z + Gd @ ctrl.update(r - y)
    assert fm.C @ z == pytest.approx(r, abs=0.01 * 1e-6)


def test_agb_control_cli(tmp_path, capsys):
    import json

    from agb_tools.cli import main
    assert main(["control", "design", "--json", "--speeds", "8000", "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stability_full_model"][0]["lqr"]["stable"]
    assert doc["modes"]["zeta_ratio_lqr"][1] > 6
    assert main(["control", "rootlocus", "--n", "21", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "root_locus.png").is_file()
    capsys.readouterr()
    assert main(["control", "design", "--speeds", "a:b"]) == 2
    assert main(["control", "design", "--rpm", "20000", "--speeds", "none"]) == 2
    assert main(["control", "design", "--set", "lqr.state_unit=-1", "--speeds", "none"]) == 2


def test_bad_errors_never_reach_the_observer(design):
    """Before: one 1e308 measurement made the LQR output NaN forever. Now it is
    rejected (counted): u(k) (which does not use e(k)) is still computed, the observer
    predicts without correction, the integral holds; the outputs stay finite and
    return to those of a controller that never saw the bad samples."""
    rng = np.random.default_rng(2)
    es = rng.normal(0.0, 2e-6, (400, 2))
    clean, hit = build_controller("lqr"), build_controller("lqr")
    F, G = design.dm.F, design.dm.G
    diff = []
    for k, e in enumerate(es):
        if k == 50:
            for bad in ([1e308, 0.0], [math.nan, 0.0], [0.0, -math.inf], [2e-3, 0.0]):
                xh = hit.xh.copy()
                u = hit.update(np.array(bad))
                assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 5.0)
                np.testing.assert_allclose(hit.xh, F @ xh + G @ u, rtol=1e-12, atol=1e-30)
            assert hit.rejected == 4 and hit.resets == 0
        diff.append(np.abs(hit.update(e) - clean.update(e)).max())
    assert np.all(np.isfinite(diff))
    # the clean controller never saw the 4 bad samples; the hit one ran 4 extra steps of
    # prediction (integral held: zi equal): a decaying observer error (|z| <= 0.73 ->
    # 0.73^300 ~ 1e-41). Observed peak 0.69 V, 3e-10 V 150 steps later, 1e-15 at the end
    assert max(diff[50:60]) > 1e-3 and max(diff[-50:]) < 1e-9

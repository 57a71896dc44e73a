"""Margins of the sampled-data loop across speed (issue 14,
agb_controller/margins.py): the loop's pieces against their peers in frf.py,
lqr.py and root_locus.py (verification), disk-margin closed forms, and the
issue's must-shows on the calibrated rig: the scheduled LQR's first-pair
damping over 0-12,000 rpm (checked between the design points too), the
margins table per controller and the worst case over the uncertainty."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_controller import margins as M

TS = 2e-4


@pytest.fixture(scope="module")
def plant7k():
    return M.sampled_plant(7000.0)


@pytest.mark.verification
def test_valve_state_space_is_frf_valve_tf():
    from agb_controller.frf import valve_tf
    g = M.small_signal_slope()[0]
    Av, bv, cv, dv = M._valve_ss(g)
    for f in (1.0, 50.0, 300.0, 2000.0):
        z = np.exp(2j * math.pi * f * TS)
        ss = cv @ np.linalg.solve(z * np.eye(2) - Av, bv) + dv
        assert ss == pytest.approx(valve_tf(z, g), rel=1e-12)


@pytest.mark.verification
@pytest.mark.parametrize("mode", ["p", "pid", "pid_retuned", "lqr"])
def test_controller_state_space_is_the_frf_transfer_function(mode):
    """y -> u of controller_ss is -C(z) of frf.py's u = C(z) e (e = -y)."""
    from agb_controller.frf import lqr_controller_tf, p_controller_tf, pid_controller_tf
    from agb_controller.lqr import design_from_params
    cp = load("controller")
    ss = M.controller_ss(mode, cp)
    z = np.exp(2j * math.pi * np.array([3.0, 120.0, 900.0]) * TS)
    K = M._ctrl_frf(ss, z)
    for i, zi in enumerate(z):
        if mode == "p":
            C = np.diag(p_controller_tf(zi, cp.floats("p.kp", 2), cp.float("p.cutoff"), TS))
        elif mode == "lqr":
            C = lqr_controller_tf(zi, design_from_params(cp))
        else:
            C = np.diag(pid_controller_tf(zi, cp.floats(f"{mode}.kp", 2), cp.floats(f"{mode}.ki", 2),
                                          cp.floats(f"{mode}.kd", 2), cp.float(f"{mode}.derivative_cutoff"), TS))
        np.testing.assert_allclose(K[i], -C, rtol=1e-9, atol=1e-9 * np.abs(C).max())


@pytest.mark.verification
def test_closed_loop_without_valves_is_lqr_and_pid_peers():
    """Without valves the loop matrix has the eigenvalues of lqr.full_closed_loop_matrix
    and root_locus.pid_discrete_matrix (same laws, other state orderings)."""
    from agb_controller.design_model import full_model, zoh
    from agb_controller.lqr import design_from_params, full_closed_loop_matrix
    from agb_controller.root_locus import pid_discrete_matrix
    cp = load("controller")
    pl = M.sampled_plant(7000.0, valve_slope=0.0)
    fm = full_model(7000.0)
    Fd, Gd = zoh(fm.A, fm.B, TS)
    peers = {"lqr": full_closed_loop_matrix(design_from_params(cp), Fd, Gd, fm.C),
             "pid_retuned": pid_discrete_matrix(Fd, Gd, fm.C, *(cp.floats(f"pid_retuned.{k}", 2)
                                                                 for k in ("kp", "ki", "kd")),
                                                cp.float("pid_retuned.derivative_cutoff"), TS)}
    for mode, peer in peers.items():
        a = np.sort_complex(np.linalg.eigvals(M.closed_loop(pl, M.controller_ss(mode, cp))))
        b = np.sort_complex(np.linalg.eigvals(peer))
        # the peer's PID state keeps e_prev and I/D of the previous step: extra zero poles only
        a, b = a[np.abs(a) > 1e-8], b[np.abs(b) > 1e-8]
        assert len(a) == len(b)
        assert np.abs(a - b).max() < 1e-8


@pytest.mark.verification
def test_disk_margin_closed_forms():
    """Balanced disk (sigma = 0): alpha = 2 is the ideal (gain 0..inf, 90 deg);
    alpha = 0.5 guarantees gain [0.6, 1.667] (-4.44 .. +4.44 dB) and 28.07 deg."""
    g = M.disk_gain_phase(0.5)
    assert g["gain_db"] == pytest.approx([20 * math.log10(0.6), 20 * math.log10(5 / 3)], rel=1e-12)
    assert g["phase_deg"] == pytest.approx(math.degrees(2 * math.atan(0.25)), rel=1e-12)
    assert M.disk_gain_phase(0.0)["phase_deg"] == 0.0
    # SISO loop L = k / (z - a) ... a static gain loop L = 1 has S = 1/2: alpha infinite
    # a static loop gain k: S = 1/(1+k), alpha = 1/|S - 1/2| = 2 (1+k)/|1-k|
    for k in (0.3, 3.0):
        s = 1 / (1 + k)
        assert 1 / abs(s - 0.5) == pytest.approx(2 * (1 + k) / abs(1 - k))


def _scheduled_rows(rpms):
    return M.speed_sweep(rpms, ("lqr_scheduled",), margins=False)


#: [rpm] "after the critical speeds": the uncontrolled run-up peaks at 7,651 rpm (the first pair's
#: criticals at 117-129 Hz, 7,000-7,700 rpm); from 8,500 rpm on the speed is past both criticals' half-power band
AFTER_CRITICALS_RPM = 8500.0


def test_scheduled_lqr_is_stable_and_damped_between_design_points():
    """Must-shows (issue 14) between the design points (500 rpm off every grid speed; the
    250 rpm grid in the slow test), on the full sampled loop with the valves: first-pair
    damping ratio >= 0.2 over the whole range, and past the critical speeds the steady
    1X unbalance response not above the uncontrolled one. Measured (fitted rig, 250 rpm
    grid): zeta1 0.31-0.40 (lowest 0.31 at 9,000 rpm); 1X / off from 8,500 rpm on
    0.30-0.95 (largest at 12,000 rpm)."""
    rows = _scheduled_rows(np.arange(500.0, 12000.0, 1000.0))
    growth = max(r["lqr_scheduled"]["growth_per_s"] for r in rows)
    zeta = min(r["lqr_scheduled"]["zeta_min_pair1"] for r in rows)
    assert growth < M.GROWTH_FLOOR
    assert zeta >= 0.2
    for r in rows:
        if r["rpm"] >= AFTER_CRITICALS_RPM:
            assert r["lqr_scheduled"]["unbalance_ratio_to_off"] <= 1.0, r["rpm"]


@pytest.mark.slow
def test_scheduled_lqr_stable_and_damped_on_a_250_rpm_grid():
    rows = _scheduled_rows(np.arange(0.0, 12000.1, 250.0))
    assert all(r["lqr_scheduled"]["stable"] for r in rows)
    assert min(r["lqr_scheduled"]["zeta_min_pair1"] for r in rows) >= 0.2
    assert max(r["lqr_scheduled"]["unbalance_ratio_to_off"] for r in rows if r["rpm"] >= AFTER_CRITICALS_RPM) <= 1.0


@pytest.mark.verification
def test_unbalance_ratio_is_the_sensitivity_in_the_unbalance_direction(plant7k):
    """The steady 1X response relative to off is the output sensitivity S = (I - P K)^-1
    at the spin frequency applied to the open-loop orbit: never above sigma_max |S|; and
    sensitivity_at is sigma_max (I - P K)^-1 (a static gain K = k I, S formed directly)."""
    for mode in ("pid_retuned", "lqr_scheduled"):
        c = M.controller_ss(mode, rpm=7000.0)
        ratio = M.unbalance_response(plant7k, c) / M.unbalance_response(plant7k, None)
        assert ratio <= M.sensitivity_at(plant7k, c, 7000.0 / 60.0)[0] * (1 + 1e-9)
    # u = k y with k scalar: S = (I - k P)^-1; check against the closed-loop matrix' response
    k = -2e4
    c = (np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((2, 1)), k * np.eye(2))
    f = 7000.0 / 60.0
    z = np.exp(2j * math.pi * f * TS)
    P = M._frf(plant7k.A, plant7k.B, plant7k.C, np.array([z]))[0]
    S = np.linalg.inv(np.eye(2) - k * P)
    assert M.sensitivity_at(plant7k, c, f)[0] == pytest.approx(np.linalg.svd(S, compute_uv=False)[0], rel=1e-9)


# ------------------------------------------------------------------ margins table (must-show)
@pytest.fixture(scope="module")
def table():
    """The margins table at five speeds (0, 4,000, 7,000, 10,000, 12,000 rpm) for every
    controller, calibrated rig, valves at their small-signal slope."""
    return M.speed_sweep([0.0, 4000.0, 7000.0, 10000.0, 12000.0])


def test_margins_table_across_speed_per_controller(table):
    """Must-show (issue 14), measured over 0-12,000 rpm every 1,000 rpm (fitted rig; disk
    margin to 1.2 kHz, worst channel): p 0.26-0.49, pid_retuned 0.90-0.95, lqr 0.72-0.86,
    lqr_scheduled 0.74-1.02 (docs/notes/issue-14.md has the table); J4's PID
    diverges statically below ~9.5 krpm (README, controller.yaml: a real pole, +233 1/s at
    0 rpm with the valves) and has margin 0 there. The physical truths asserted: the
    stable controllers are stable at every speed with a positive margin; J4's PID's
    divergence is static (a real pole) where it diverges."""
    for r in table:
        for m in ("p", "pid_retuned", "lqr", "lqr_scheduled"):
            a = r[m]
            assert a["stable"], (r["rpm"], m, a["growth_per_s"])
            assert a["disk_margin"] > 0 and a["disk_margin"] == min(a["disk_margin_channels"])
            assert a["disk_margin_mimo"] <= a["disk_margin"] + 1e-9   # the bound lies below loop-at-a-time
    for r in table[:3]:                                              # 0, 4,000, 7,000 rpm
        a = r["pid"]
        assert not a["stable"] and a["growth_hz"] < 1.0 and a["disk_margin"] == 0.0


@pytest.mark.verification
def test_disk_margin_guarantees_simultaneous_gain_changes(table):
    """Inside the MIMO disk the loop stays stable: both valve channels' gain scaled
    to 0.98 x the ends of the guaranteed interval (scheduled LQR, 10,000 rpm)."""
    a = table[3]["lqr_scheduled"]
    alpha = a["disk_margin_mimo"]
    lo, hi = (2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)
    pl = M.sampled_plant(10000.0)
    Ac, Bc, Cc, Dc = M.controller_ss("lqr_scheduled", rpm=10000.0)
    for k in (lo / 0.98, hi * 0.98):
        b = M.analyse(pl, (Ac, Bc, k * Cc, k * Dc), margins=False)
        assert b["growth_per_s"] < M.GROWTH_FLOOR, k


def test_scheduled_first_pair_damping_at_the_table_speeds(table):
    """Must-show (issue 14): first-pair damping ratio >= 0.2 (measured 0.36-0.40)."""
    assert min(r["lqr_scheduled"]["zeta_min_pair1"] for r in table) >= 0.2


def test_single_point_lqr_response_rises_above_off_past_10_krpm(table):
    """The issue's observation, reproduced on the linear loop: the steady 1X unbalance
    response of the single-point LQR exceeds the uncontrolled one past 10,000 rpm
    (measured 1.15 x at 10,000, 1.30 x at 12,000 rpm), while it is far below at the
    critical speeds (0.24 x at 7,000 rpm)."""
    assert table[2]["lqr"]["unbalance_ratio_to_off"] < 0.5
    assert table[3]["lqr"]["unbalance_ratio_to_off"] > 1.0 and table[4]["lqr"]["unbalance_ratio_to_off"] > 1.0


def test_scheduled_lqr_response_after_the_critical_speeds_not_above_off(table):
    """Must-show (issue 14): the scheduled LQR's vibration after the critical speeds no
    longer rises above the uncontrolled level (steady 1X response, 10,000 and 12,000 rpm).
    Measured: 0.65 / 0.95 (single-point LQR 1.15 / 1.30; J4's weights alone, scheduled,
    1.11 / 1.35). By design (scheduled_lqr.py, controller.yaml lqr_scheduled): the valves in
    the design model, a weight on the disc's forward 1X whirl at the running speed and a
    larger integral weight."""
    for r in table[3:]:
        assert r["lqr_scheduled"]["unbalance_ratio_to_off"] <= 1.0, r["rpm"]


# ------------------------------------------------------------------ uncertainty
@pytest.mark.verification
def test_nominal_perturbation_is_the_calibrated_model():
    from agb_controller.design_model import full_model
    a, b = full_model(7000.0), M.Perturbation({}).full_model(7000.0)
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_allclose(a.B, b.B, rtol=1e-15, atol=0)        # B* x n/n: round-off
    c = M.Perturbation({"film_k_scale": 1.2, "valve_exponent": 2.65}).full_model(7000.0)
    np.testing.assert_allclose(c.K, 1.2 * a.K)
    np.testing.assert_allclose(c.Bstar, a.Bstar * 2.65 / 2.09)


def test_uncertainty_box_is_the_calibration_intervals():
    """The box's housing and valve-law rows are calibration.yaml's `fitted` 1-sigma
    intervals (read from its comment block) around the values in force."""
    from pathlib import Path

    import agb_plant_sim
    text = (Path(agb_plant_sim.__file__).parent / "config" / "calibration.yaml").read_text()
    assert "n  = 2.09      [1.54, 2.65]" in text
    assert "kX = 8.64e6 N/m [7.46e6, 1.00e7]     kY = 6.24e6 N/m [5.61e6, 6.95e6]" in text
    assert "c  = 1160 N s/m [787, 1712]" in text
    U = M.UNCERTAINTY
    assert U["valve_exponent"] == (1.54, 2.09, 2.65)
    assert U["housing_kx"] == (7.46e6, 8.64e6, 1.00e7) and U["housing_ky"] == (5.61e6, 6.24e6, 6.95e6)
    assert U["housing_c"] == (787.0, 1160.0, 1712.0)
    rp = load("rotor")
    assert rp.float("gas_bearing.support.kx") == U["housing_kx"][1]
    assert rp.float("gas_bearing.support.cy") == U["housing_c"][1]
    assert len(M.corners()) == 2 ** len(U) and len(M.monte_carlo(3)) == 3


def test_worst_case_over_a_small_monte_carlo():
    """Must-show (issue 14), the small version (the CLI runs more: `agb control margins
    --samples N --corners`): the nominal model, the steepest valve slope and two Monte
    Carlo samples at 10,000 rpm: the scheduled LQR stays stable and the worst case is no
    better than the nominal (it is among the cases)."""
    cases = [dict(), {"valve_slope": M.UNCERTAINTY["valve_slope"][2]}] + M.monte_carlo(2, seed=1)
    r = M.robustness([10000.0], cases, ("lqr_scheduled",))
    x = r["modes"]["lqr_scheduled"]
    assert len(x["disk_margin"]) == 4 and x["stable_fraction"] == 1.0
    assert x["worst_disk_margin"] == min(x["disk_margin"]) <= x["disk_margin"][0]
    assert x["worst_zeta_pair1"] >= 0.2


# ------------------------------------------------------------------ CLI
def test_agb_control_margins_and_schedule_cli(tmp_path, capsys):
    import json

    from agb_tools.cli import main
    assert main(["control", "margins", "--speeds", "7000,11000", "--controllers", "pid_retuned,lqr_scheduled",
                 "--out", str(tmp_path), "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (tmp_path / "control_margins.png").stat().st_size > 10_000
    assert [r["rpm"] for r in d["rows"]] == [7000.0, 11000.0]
    row = d["rows"][1]["lqr_scheduled"]
    assert row["stable"] and row["disk_margin"] > 0 and len(row["pair1_zeta"]) == 2
    assert all(abs(e["im"]) < 2 * math.pi * 500 for e in row["eigenvalues_below_500hz"])
    assert main(["control", "sensitivity", "--speeds", "10000,12000", "--controllers", "lqr,lqr_scheduled",
                 "--at", "12000", "--out", str(tmp_path), "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (tmp_path / "sync_sensitivity.png").stat().st_size > 10_000
    r = d["rows"][1]
    assert r["rpm"] == 12000.0 and r["lqr"]["unbalance_ratio_to_off"] > 1.0 >= r["lqr_scheduled"]["unbalance_ratio_to_off"]
    assert r["lqr_scheduled"]["unbalance_ratio_to_off"] <= r["lqr_scheduled"]["sync_sensitivity"] * (1 + 1e-9)
    assert main(["control", "schedule", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "|K| varies" in out and (tmp_path / "lqr_schedule.png").is_file()
    assert main(["control", "margins", "--controllers", "lqr,foo", "--no-plot"]) == 2
    assert "--controllers: unknown ['foo']" in capsys.readouterr().err
    assert main(["control", "margins", "--speeds", "0:20000:1000", "--no-plot"]) == 2


# ------------------------------------------------------------------ run-up (core loop, no ROS)
def _core_runup(mode, r0=1000.0, r1=12000.0, rate=4000.0):
    """In-process run-up (PlantSimulation with the valves, the controller core fed the
    plant's speed every step as controller_node does): radial disc displacement."""
    from agb_controller.pid import build_controller
    from agb_plant_sim.plant import PlantSimulation
    sim = PlantSimulation(load("plant"))
    ctrl = build_controller(mode)
    sim.omega = sim.omega_target = r0 * math.pi / 30
    sim.set_speed(r1 * math.pi / 30, rate * math.pi / 30)
    y = np.zeros(2)
    rpm, rad = [], []
    for _ in range(int(((r1 - r0) / rate + 0.05) / sim.dt)):
        if hasattr(ctrl, "set_speed"):
            ctrl.set_speed(sim.omega)
        m = sim.step(ctrl.update(-y))
        y = np.array([m["x"], m["y"]])
        rpm.append(sim.omega * 30 / math.pi)
        rad.append(math.hypot(*y))
    return np.array(rpm), np.array(rad)


@pytest.fixture(scope="module")
def runups():
    return {m: _core_runup(m) for m in ("off", "lqr", "lqr_scheduled")}


def _bins(run, lo=9000.0, hi=12000.0, w=500.0):
    rpm, rad = run
    return np.array([rad[(rpm >= a) & (rpm < a + w)].max() for a in np.arange(lo, hi, w)])


@pytest.mark.slow
def test_runup_single_point_lqr_above_off_past_10_krpm(runups):
    """The issue's premise on the run-up (1,000 -> 12,000 rpm at 4,000 rpm/s): measured
    peak per 500 rpm, 10,000-12,000 rpm: LQR 3.82/3.70/3.52/3.30 um vs off 3.42/3.01/2.72/2.50 um;
    at the critical speeds (7,000-8,000 rpm) LQR 3.37 um vs off 16.75 um."""
    off, lqr = _bins(runups["off"], 10000.0), _bins(runups["lqr"], 10000.0)
    assert np.all(lqr > off)
    assert _bins(runups["lqr"], 7000.0, 8000.0).max() < 0.5 * _bins(runups["off"], 7000.0, 8000.0).max()


@pytest.mark.slow
def test_runup_scheduled_lqr_not_above_off_after_the_critical_speeds(runups):
    """Must-show (issue 14) on the run-up: after the critical speeds (9,000-12,000 rpm)
    the scheduled LQR's peak displacement is not above the uncontrolled one. Measured
    (peak per 500 rpm, 9,000-12,000 rpm): lqr_scheduled 2.12/2.14/2.14/2.14/2.18/2.20 um vs
    off 5.02/4.01/3.42/3.01/2.72/2.50 um (single-point LQR 3.85/3.86/3.82/3.70/3.52/3.30 um);
    at the critical speeds (7,000-8,000 rpm) 1.89 um vs off 16.75 um."""
    assert np.all(_bins(runups["lqr_scheduled"]) <= _bins(runups["off"]))

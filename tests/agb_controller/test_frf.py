"""Closed-loop FRF to a disc force (agb_controller/frf.py): checked against the
continuous-time model and against the time-domain simulation, then J3's
trend for the P gain (Figs. 13-14, thesis Fig. 4.4)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_controller.frf import closed_loop_frf, p_controller_tf, valve_tf
from agb_controller.pid import PController
from agb_plant_sim.plant import PlantSimulation

J3 = ["fe_linear.bearing_overrides=['injection.supply_pressure=7.0e5']"]
TS = 2e-4


@pytest.fixture(scope="module")
def pp():
    return load("plant", J3)


def test_open_loop_matches_the_continuous_model(pp):
    """Below 100 Hz (ωTs < 0.13) the ZOH response of a force held per sample
    equals the continuous C (jωI - A)^-1 E within the hold's half-sample delay
    (|1 - e^{-jωTs/2}| ~ 6 %); magnitudes agree to (ωTs)²/24 < 0.1 %."""
    from agb_controller.design_model import full_model
    fm = full_model(2000.0, pp)
    f = 80.0
    Hd = closed_loop_frf(2000.0, [f], None, pp, TS)["H"][0]
    w = 2 * math.pi * f
    Hc = fm.C @ np.linalg.solve(1j * w * np.eye(fm.A.shape[0]) - fm.A, fm.E)
    assert np.abs(Hd) == pytest.approx(np.abs(Hc), rel=1e-3)


def test_closed_loop_frf_matches_the_time_domain_simulation(pp):
    """A sinusoidal disc force through the simulated plant (ideal valves) in
    closed loop with the P controller settles to |H(f)| F0."""
    kp, cutoff, f, f0 = -1.0e5, 1.0e4, 120.0, 1.0
    H = closed_loop_frf(2000.0, [f], lambda z: p_controller_tf(z, [kp, kp], cutoff, TS), pp, TS)["H"][0]
    sim = PlantSimulation(load("plant", [*J3, "fe_linear.valves=false", "unbalance.me=0.0"]))
    sim.omega = sim.omega_target = 2000 * math.pi / 30
    ctrl = PController([kp, kp], cutoff, TS, limit=1e9)
    y = np.zeros(2)
    n = int(1.5 / TS)                       # > 10 decay times of the least damped closed-loop mode
    ys = np.empty(n)
    for k in range(n):
        u = ctrl.update(-y)
        m = sim.step(u, (0.0, f0 * math.sin(2 * math.pi * f * k * TS)))
        y = np.array([m["x"], m["y"]])
        ys[k] = y[1]
    tail = ys[-int(0.25 / TS):]
    amp = 0.5 * (tail.max() - tail.min())
    # the force is sampled at the start of each step and held: the simulated
    # input is the ZOH of the sinusoid the FRF assumes; the sampled peak of a
    # 42-samples-per-period sinusoid is within 0.3 % of its amplitude
    assert amp == pytest.approx(abs(H[1, 1]) * f0, rel=0.01)


def _j3_sweep(pp):
    freqs = np.linspace(50, 400, 351)
    peaks, fpk = [], []
    for kp in [0.0, -0.5e5, -1e5, -1.5e5, -2e5]:
        ctrl = None if kp == 0 else (lambda z, kp=kp: p_controller_tf(z, [kp, kp], 1e4, TS))
        a = np.abs(closed_loop_frf(2000.0, freqs, ctrl, pp, TS)["H"][:, 1, 1])
        peaks.append(a.max())
        fpk.append(freqs[a.argmax()])
    return np.array(peaks), np.array(fpk)


@pytest.fixture(scope="module")
def j3_sweep(pp):
    return _j3_sweep(pp)


def test_j3_trend_p_gain_softens(j3_sweep):
    """J3 Fig. 9 / thesis Fig. 4.4 at 2,000 rpm, 7 bar: raising the P gain (J3's
    +0.5e5 ... +2e5 V/m, agb's negative) lowers the natural frequency (film
    softening): calibrated rig 128 -> 62 Hz."""
    peaks, fpk = j3_sweep
    assert np.all(np.diff(fpk) < 0)
    # order of magnitude of thesis Fig. 4.4 (0.005-0.04 mm/N): open loop 0.0085 mm/N here
    assert 5e-6 < peaks[0] < 4e-5


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="the horizontal peak RISES 8.5 -> 8.6 -> 9.0 -> 10.1 -> 13.5 um/N over "
                   "J3's Kp sweep (calibrated rig) vs J3 Figs. 13-14 falling (to < half): the open loop is damped "
                   "by the housing damper (zeta ~0.04) and the softening raises the compliance faster than it "
                   "adds squeeze damping (scoreboard row J3-P-peak)")
def test_j3_trend_p_gain_damps(j3_sweep):
    """J3 Figs. 13-14: every step of the P gain lowers the resonance peak, the
    last to less than half of the open loop's."""
    peaks, _ = j3_sweep
    assert np.all(np.diff(peaks) < 0)
    assert peaks[-1] < 0.5 * peaks[0]


def test_valve_small_signal_model():
    """The linearised valve: unit static gain with the feed-forward when the
    stack slope is 1, and its poles are the local loop's (piezo_valve)."""
    assert valve_tf(1.0, 1.0) == pytest.approx(1.0, rel=1e-12)
    lag = valve_tf(np.exp(2j * math.pi * 150 * TS), 0.605)
    assert abs(lag) < 1 and np.angle(lag) < 0           # a lag at the first modes


def _settled_amplitude(ctrl, plant_ov, f, axis, f0=1.0, rpm=0.0, seconds=1.5):
    sim = PlantSimulation(load("plant", [*plant_ov, "fe_linear.valves=false", "unbalance.me=0.0"]))
    sim.omega = sim.omega_target = rpm * math.pi / 30
    y = np.zeros(2)
    n = int(seconds / TS)
    ys = np.empty(n)
    for k in range(n):
        u = ctrl.update(-y)
        fk = f0 * math.sin(2 * math.pi * f * k * TS)
        m = sim.step(u, (fk, 0.0) if axis == 0 else (0.0, fk))
        y = np.array([m["x"], m["y"]])
        ys[k] = y[axis]
    tail = ys[-int(0.25 / TS):]
    return 0.5 * (tail.max() - tail.min())


def test_lqr_frf_matches_the_time_domain_simulation():
    """The observer-based compensator's C(z) (derived, not simulated) gives the
    same settled response as the StateFeedbackController stepped with the plant."""
    from agb_controller.frf import lqr_controller_tf
    from agb_controller.lqr import design_from_params
    from agb_controller.pid import build_controller
    d = design_from_params()
    f = 130.0
    H = closed_loop_frf(0.0, [f], lambda z: lqr_controller_tf(z, d), None, TS)["H"][0]
    amp = _settled_amplitude(build_controller("lqr"), [], f, axis=0)
    assert amp == pytest.approx(abs(H[0, 0]), rel=0.01)


def test_j4_fig6_lqr_and_retuned_pid_damp_the_impulse_response():
    """J4 Fig. 6 (0 rpm, impulse FRF, open vs closed loop): "both control
    strategies effectively and significantly increase the damping". Calibrated
    rig: the LQR and pid_retuned (NOT the thesis' gains, controller.yaml) lower
    both resonance peaks to less than half (open 5.6 / 6.3 um/N; LQR 1.9 / 2.0;
    pid_retuned 1.8 / 2.0). J4's PID as printed is UNSTABLE here (static
    divergence in Y: KpY B*yy = 2.86 MN/m against the 2.85 MN/m of film +
    housing), so its FRF is no measurement: asserted unstable, so it stays known
    (scoreboard rows J4-PID-stable, J4-F6-PID-*)."""
    from agb_controller.design_model import full_model, zoh
    from agb_controller.frf import lqr_controller_tf, pid_controller_tf
    from agb_controller.lqr import design_from_params
    from agb_controller.root_locus import pid_discrete_matrix
    cp = load("controller")

    def pid(section):
        g = cp.section(section)
        return dict(kp=g.floats("kp", 2), ki=g.floats("ki", 2), kd=g.floats("kd", 2),
                    cutoff_hz=g.float("derivative_cutoff"))

    rt = pid("pid_retuned")
    d = design_from_params()
    freqs = np.linspace(30, 400, 371)
    peak = {}
    for name, c in [("open", None), ("pid_retuned", lambda z: pid_controller_tf(z, ts=TS, **rt)),
                    ("lqr", lambda z: lqr_controller_tf(z, d))]:
        a = np.abs(np.diagonal(closed_loop_frf(0.0, freqs, c, None, TS)["H"], axis1=1, axis2=2))
        peak[name] = a.max(axis=0)
    assert np.all(peak["lqr"] < 0.5 * peak["open"])
    assert np.all(peak["pid_retuned"] < 0.5 * peak["open"])
    fm = full_model(0.0)
    F, G = zoh(fm.A, fm.B, TS)
    j4 = pid("pid")
    lam = np.linalg.eigvals(pid_discrete_matrix(F, G, fm.C, j4["kp"], j4["ki"], j4["kd"], j4["cutoff_hz"], TS))
    assert np.abs(lam).max() > 1.01                 # a real pole at +286 1/s: |z| = 1.059


@pytest.mark.slow
def test_cli_frf_compare_and_sweep(tmp_path):
    import json
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "agb_tools", "control", "frf", "--controllers", "open,lqr",
                        "--rpm", "0", "--pressure", "4", "--json", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    a = {k: np.array(v) for k, v in doc["amplitude_m_per_N"].items()}
    assert a["lqr"].max() < a["open"].max()
    assert (tmp_path / "frf_controllers.png").exists()
    r = subprocess.run([sys.executable, "-m", "agb_tools", "control", "frf", "--controllers", "warp",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "warp" in r.stderr

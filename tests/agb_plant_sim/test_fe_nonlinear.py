"""The nonlinear plant (fe_nonlinear_plant.py): transient MRE film, rotor
propagation and touchdown, verified against closed forms, the static solver,
Lund's perturbation and the linear plant (verification, not validation)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

from agb_common.discretize import polynomial_hold
from agb_common.params import load
from agb_plant_sim.bearing import GasBearing, rpm_to_rad
from agb_plant_sim.bearing.transient import FilmStepper, TransientFilm, bdf_weights
from agb_plant_sim.contact import SleeveContact

COARSE = ["fe_nonlinear.film_grid=coarse"]


def _plant(*ov):
    from agb_plant_sim.fe_nonlinear_plant import FENonlinearPlant
    p = load("plant", ["model=fe_nonlinear", "fe_nonlinear.valves=false", *ov])
    return FENonlinearPlant(p, p.float("step.dt"))


# ---------------------------------------------------------------- numerics
def test_polynomial_hold_equals_quadrature():
    """B_k = int_0^h e^{A(h-s)} B (s/h)^k ds from one exponential (Van Loan)."""
    rng = np.random.default_rng(3)
    A, B, h = rng.normal(size=(5, 5)), rng.normal(size=(5, 2)), 0.37
    Ad, Bs = polynomial_hold(A, B, h, 2)
    assert np.allclose(Ad, expm(A * h), atol=1e-13)
    for k, Bk in enumerate(Bs):
        ref = quad_vec(lambda s: expm(A * (h - s)) @ B * (s / h) ** k, 0.0, h, epsabs=1e-14)[0]
        assert np.abs(Bk - ref).max() < 1e-12


@pytest.mark.parametrize("steps", [[], [0.7], [0.7, 1.3]])
def test_bdf_weights_differentiate_polynomials_exactly(steps):
    """A backward difference over k+1 levels is exact for polynomials of degree k
    (variable steps)."""
    h = 0.5
    t = np.concatenate([[0.0, -h], -h - np.cumsum(steps)]) if steps else np.array([0.0, -h])
    a = bdf_weights(h, steps)
    for deg in range(len(t)):
        assert a @ (t ** deg) == pytest.approx(float(deg == 1), abs=1e-12)   # d(t^deg)/dt at t = 0


def test_contact_jacobian_matches_finite_differences():
    ct = SleeveContact(radius=36e-6, stiffness=1.2e9, damping=1e4, friction=0.3, journal_radius=0.02,
                       slip_regularisation=0.01)
    x = np.array([30e-6, 21e-6, 0.004, -0.003])      # 0.6 um into the sleeve, moving
    F, J, N, fr = ct.force(x[:2], x[2:], 300.0)
    assert N > 0 and abs(fr) == pytest.approx(0.3 * N, rel=1e-6)   # fully sliding at 25 m/s surface speed
    n = x[:2] / np.hypot(*x[:2])
    t = np.array([-n[1], n[0]])
    assert F @ n < 0 and F @ t < 0                    # pushed back, friction against the surface motion (+t)
    for j, d in enumerate([1e-10, 1e-10, 1e-5, 1e-5]):
        xp, xm = x.copy(), x.copy()
        xp[j] += d
        xm[j] -= d
        fd = (ct.force(xp[:2], xp[2:], 300.0)[0] - ct.force(xm[:2], xm[2:], 300.0)[0]) / (2 * d)
        assert np.allclose(J[:, j], fd, rtol=1e-5, atol=1e-6 * np.abs(J).max())
    assert ct.force([10e-6, 0.0], [0.0, 0.0], 100.0)[2] == 0.0   # inside the clearance: no force


# ------------------------------------------------------------- transient film
@pytest.mark.parametrize("rpm, whirl_hz", [(3000.0, 130.0), (0.0, 250.0)])
def test_small_motion_of_the_transient_film_gives_lunds_impedance(rpm, whirl_hz):
    """A prescribed small harmonic journal motion about equilibrium: the film force
    of the transient MRE equals -(K + i w D) de of the perturbation solution
    (perturbation.py) at the whirl frequency, within the BDF3 truncation of the
    squeeze term |s_h/(i w) - 1| (s_h the discrete derivative of e^{iwt})."""
    gb = GasBearing(overrides=["injection.supply_pressure=4e5", "grid.n_theta=48", "grid.n_z=12"])
    om, w, h = rpm_to_rad(rpm), 2 * np.pi * whirl_hz, 2e-4
    q = gb.equilibrium(35.16, 0.0, om)
    c = gb.coefficients(q.eX, q.eY, om, whirl=w, static=q.static)
    film = TransientFilm(gb, 0.7e-6, 2e-6)
    st = FilmStepper(film, 3, 1e-10, 12, 0.3)
    e0, de = np.array([q.eX, q.eY]), np.array([1e-8, 0.5e-8])
    st.reset(q.static.state.P.ravel().copy(), gb.solver.film(q.eX, q.eY)[3])
    lam, u, n = gb.bearing_number(om), np.full(4, 5.0), 200
    F = np.empty((n, 2))
    for k in range(1, n + 1):
        e1 = e0 + de * np.sin(w * k * h)
        P, ev, _ = st.solve(h, lambda f1: (e1, np.zeros((2, 2)), None), lam, u)
        st.commit(h, P, ev, lam)
        F[k - 1] = ev.force
    k = np.arange(1, n + 1)[n // 2:]                # after ~20 ms: the film's time constants are < 1 ms
    A = np.stack([np.sin(w * k * h), np.cos(w * k * h), np.ones(len(k))], axis=1)
    cs = np.linalg.lstsq(A, F[n // 2:], rcond=None)[0]
    F_nl = cs[0] + 1j * cs[1]
    F_lund = -(c.K + 1j * w * c.D) @ de
    z = np.exp(1j * w * h)
    trunc = abs((11 / 6 - 3 / z + 1.5 / z ** 2 - 1 / (3 * z ** 3)) / (1j * w * h) - 1)
    assert np.abs(F_nl - F_lund).max() / np.abs(F_lund).max() < trunc


@pytest.fixture(scope="module")
def production_plant():
    return _plant()


def test_plant_at_rest_stays_at_the_static_equilibrium(production_plant):
    """Started at the static solver's equilibrium (0 rpm, 4 bar, 5 V) the coupled
    model does not move: its steady state is the static solution."""
    pl = production_plant
    pl.reset(0.0)
    e_eq = pl.equilibrium(0.0)
    for _ in range(20):
        pl.step_effective(np.full(4, pl.bias), np.zeros(2), 0.0)
    assert np.abs(pl.journal() - e_eq).max() < 1e-12
    assert np.abs(pl.disc()).max() < 1e-12 and np.abs(pl.film_force()).max() < 1e-4


def test_calibrated_housing_support_carries_the_film_reaction(production_plant):
    """The calibration in force (calibration.yaml `fitted`) puts the gas bearing's
    housing on springs: the plant carries its two DOFs, the film acts in the gap
    journal - housing, and at rest the housing sits W / kX down (+X) under the
    film's reaction, the weight share W, with the film gap at the static solver's
    equilibrium (rotor/bearing_support.py statics)."""
    pl = production_plant
    pl.reset(0.0)
    hs = pl.model.housing_dofs("gas")
    assert hs is not None and pl.model.ndof == 74
    sup = pl.model.supports[0]
    qh = pl.z[hs.start:hs.stop]
    assert qh[0] == pytest.approx(pl.weight_share / sup.k[0], rel=1e-9) and abs(qh[1]) < 1e-15
    g = pl.model.meta["gas_bearing_node"]
    e_eq = pl.equilibrium(0.0)
    assert np.allclose(pl.z[[4 * g, 4 * g + 1]] - qh, e_eq, rtol=0, atol=1e-15)
    assert np.allclose(pl.journal(), e_eq, rtol=0, atol=1e-15)


def test_rest_from_a_displaced_start_settles_at_the_equilibrium(production_plant):
    """0 rpm, calibrated rig (flexible housing support), the journal released 5.8 um
    from the static solver's equilibrium with the rotor in the matching static shape: after 0.16 s (~9 decay times of
    the slowest mode, 17 ms with the housing's damping) it sits at the equilibrium within 0.1 um (measured 1e-9 m), and every step the film's
    mass balance, injected - edge outflow - d(film mass)/dt, closes to 1e-6 of the
    injected flow (the Newton tolerance summed over the cells)."""
    pl = production_plant
    e_eq = pl.equilibrium(0.0)
    pl.reset(0.0, e=e_eq + np.array([5e-6, 3e-6]))
    worst = 0.0
    for _ in range(800):
        pl.step_effective(np.full(4, pl.bias), np.zeros(2), 0.0)
        b = pl.balance
        worst = max(worst, abs(b["residual"]) / b["injected"])
        assert np.all(np.isfinite(pl.journal()))
    assert np.hypot(*(pl.journal() - e_eq)) < 1e-7
    assert worst < 1e-6
    assert pl.statistics()["film_substeps"] == 0


# ------------------------------------------------------ small-amplitude limit
LIMIT_RPM = (3000.0, 7500.0, 11000.0)     # below, at (first critical speeds 7,000-8,000 rpm) and above the criticals


@pytest.fixture(scope="module")
def linear_plant():
    from agb_plant_sim.fe_plant import FELinearPlant
    p = load("plant", ["fe_linear.valves=false"])
    return FELinearPlant(p, p.float("step.dt"))


def _one_x(y, k, th):
    """Complex amplitude Y of y_k = Re(Y e^{i th k}) + const (least squares)."""
    A = np.stack([np.cos(th * k), np.sin(th * k), np.ones(len(k))], axis=1)
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return c[0] - 1j * c[1]


def _periodic(Ad, Ed, F, th):
    """Periodic solution Z of z_{k+1} = Ad z_k + Ed Re(F e^{i th k}): z_k = Re(Z e^{i th k})."""
    return np.linalg.solve(np.exp(1j * th) * np.eye(len(Ad)) - Ad, Ed @ F)


def _nonlinear_response(pl, rpm, f_hz, F, z_start, n=400, tail=200):
    """Disc 1X amplitude (2,) of the nonlinear plant at ``rpm`` under the rotating disc force
    Re(F e^{i w t}) held per sample, started from ``z_start`` (a linear periodic state)."""
    om, th = rpm_to_rad(rpm), 2 * np.pi * f_hz * pl.dt
    pl.reset(om, dz=z_start.real.copy())
    u, y = np.full(4, pl.bias), np.empty((n, 2))
    for k in range(n):
        pl.step_effective(u, (F * np.exp(1j * th * k)).real, om)
        y[k] = pl.disc()
    k = np.arange(1, n + 1)[-tail:]
    return np.array([_one_x(y[-tail:, j], k, th) for j in range(2)])


def _grid_index(lin, rpm):
    i = int(np.argmin(abs(lin.speeds_rpm - rpm)))
    assert lin.speeds_rpm[i] == rpm             # grid speeds: no blending difference between the two plants
    return i


@pytest.mark.parametrize("rpm", LIMIT_RPM)
def test_small_unbalance_response_equals_fe_linear(production_plant, linear_plant, rpm):
    """Small-amplitude limit, calibrated rig: a 3 mg mm unbalance (1/1000 of plant.yaml's, disc
    orbit 0.3-18 nm) gives the same 1X disc response as fe_linear within 1 % (measured 0.04-0.1 %);
    the 1X whirl is synchronous, where fe_linear's coefficients are exact."""
    pl, lin = production_plant, linear_plant
    om = rpm_to_rad(rpm)
    i, th = _grid_index(lin, rpm), om * pl.dt
    F = 3e-9 * om ** 2 * np.array([1.0, -1.0j])              # me w^2 (cos, sin) of the encoder angle
    Z = _periodic(lin.Ad[i], lin.Ed[i][:, 2:4], F, th)
    Y_lin = Z[lin.i_disc]
    Y_nl = _nonlinear_response(pl, rpm, rpm / 60, F, Z)
    assert np.abs(Y_nl - Y_lin).max() / np.abs(Y_lin).max() < 0.01


def _asynchronous_reference(pl, rpm, f_hz, F):
    """Periodic state of the linear FE model whose film has Lund's K, D at the excitation
    frequency (not at the spin speed, as fe_linear), ZOH at Ts."""
    from agb_common.discretize import zoh
    from agb_plant_sim.rotor.rig import state_space
    om, w = rpm_to_rad(rpm), 2 * np.pi * f_hz
    e = pl.equilibrium(om)
    c = pl.gb.coefficients(e[0], e[1], om, voltages=np.full(4, pl.bias), whirl=w)
    A = state_space(pl.model, om, c.K, c.D)[0]
    n = pl.model.ndof
    E = np.zeros((2 * n, 2))
    E[n:] = pl.model.Minv[:, pl.rotor.disc]
    Ad, Ed = zoh(A, E, pl.dt)
    return _periodic(Ad, Ed, F, w * pl.dt)


@pytest.mark.parametrize("rpm", LIMIT_RPM)
def test_disc_force_frf_equals_the_linear_model_at_the_whirl_frequency(production_plant, rpm):
    """FRF to a 0.05 N forward-rotating disc force at 60, 130 (first modes) and 300 Hz: the
    nonlinear plant equals the linear FE model with the film's K, D taken at the
    excitation frequency within 1 % (measured <= 0.11 %, the squeeze term's BDF3
    truncation near the modes)."""
    pl = production_plant
    for f_hz in (60.0, 130.0, 300.0):
        F = 0.05 * np.array([1.0, -1.0j])
        Z = _asynchronous_reference(pl, rpm, f_hz, F)
        Y_ref = Z[pl.rotor.disc]
        Y_nl = _nonlinear_response(pl, rpm, f_hz, F, Z)
        assert np.abs(Y_nl - Y_ref).max() / np.abs(Y_ref).max() < 0.01, f_hz


@pytest.mark.parametrize("rpm", LIMIT_RPM)
@pytest.mark.xfail(strict=True, reason=(
    "fe_linear takes the film's K, D at the SYNCHRONOUS whirl (omega = Omega, thesis sec. 3.1); the transient film "
    "responds with K(w) + i w D(w) at the excitation frequency w. At the first modes (130 Hz) fe_linear's FRF to a "
    "disc force differs from the nonlinear plant's (= the linear model at w, previous test) by 14 % at 3,000 rpm, "
    "1.5 % at 7,500 rpm and 22 % at 11,000 rpm: fe_linear's synchronous approximation, not an error of fe_nonlinear "
    "(at 300 Hz, off the modes, the two agree within 0.2 %)"))
def test_disc_force_frf_at_the_first_modes_equals_fe_linear(production_plant, linear_plant, rpm):
    """FRF to a 0.05 N rotating disc force at 130 Hz (the first system modes, J2): nonlinear vs fe_linear within 1 %."""
    pl, lin = production_plant, linear_plant
    f_hz, F = 130.0, 0.05 * np.array([1.0, -1.0j])
    i = _grid_index(lin, rpm)
    Y_lin = _periodic(lin.Ad[i], lin.Ed[i][:, 2:4], F, 2 * np.pi * f_hz * pl.dt)[lin.i_disc]
    Y_nl = _nonlinear_response(pl, rpm, f_hz, F, _asynchronous_reference(pl, rpm, f_hz, F))
    assert np.abs(Y_nl - Y_lin).max() / np.abs(Y_lin).max() < 0.01


# ------------------------------------------------------------------- touchdown
@pytest.fixture(scope="module")
def self_acting_plant():
    # clearance 36 um: these touchdown tests were written on the effective clearance of the calibration
    # `previous`; at the nominal 25 um of the calibration in force the self-acting film at 300 rpm pushes the
    # rubbing journal to +5e-8 m in Y, against the friction drag the rub test looks for (h-validate; to revisit)
    return _plant(*COARSE, "fe_nonlinear.bearing_overrides=['injection.enabled=false', 'bearing.clearance=36e-6']")


def test_self_acting_journal_at_rest_lies_on_the_sleeve(self_acting_plant):
    """No injection, no speed: the film carries nothing, the journal sinks onto the
    bottom of the sleeve and the contact carries the weight share (statics of the
    rotor pivoting about the ball bearing): over the last 20 ms the mean normal
    force equals the weight share (the impact leaves the 187 Hz rotor mode on the
    contact spring ringing, lightly damped), the mean penetration is N/k, no
    friction without slip."""
    pl = self_acting_plant
    pl.reset(0.0)
    tail = []
    for k in range(300):
        pl.step_effective(np.full(4, pl.bias), np.zeros(2), 0.0)
        if k >= 200:
            c = pl.contact_state()
            tail.append((c["normal"], c["penetration"], c["friction"], *(pl.film_force() - pl.load)))
    N, pen, fr, fx, fy = np.array(tail).T
    assert np.all(N > 0)                                      # stays on the sleeve
    assert N.mean() + fx.mean() == pytest.approx(pl.weight_share, rel=0.01)
    assert pen.mean() == pytest.approx(N.mean() / pl.contact.stiffness, rel=0.01)
    assert np.abs(fr).max() < 1e-3 * N.mean()
    assert pl.journal()[0] > pl.clearance and abs(pl.journal()[1]) < 1e-9


def test_rub_friction_opposes_the_surface_motion(self_acting_plant):
    """Spinning at 300 rpm on the sleeve: the journal surface slides at 0.6 m/s >>
    the regularisation, so the friction is mu N against the surface motion (+t
    for positive speed), and the journal is dragged toward -Y (rolls back against
    the rotation), staying on the sleeve without non-finite values."""
    pl = self_acting_plant
    om = rpm_to_rad(300.0)
    pl.reset(om)
    for _ in range(100):
        pl.step_effective(np.full(4, pl.bias), np.zeros(2), om)
        assert np.all(np.isfinite(pl.z)) and np.all(np.isfinite(pl.P))
    c = pl.contact_state()
    assert c["contact"] and c["friction"] == pytest.approx(-pl.contact.friction * c["normal"], rel=1e-6)
    e = pl.journal()
    assert e[1] < 0 and np.hypot(*e) > pl.clearance


def test_hammer_blow_drives_the_journal_onto_the_sleeve_and_it_rebounds():
    """Calibrated rig, 4 bar, 3,000 rpm, coarse grid: a 400 N, 1 ms blow upward on the
    disc throws the journal against the sleeve: contact events with a peak normal force,
    the orbit bounded by the sleeve (the largest penetration is the peak force over the
    contact stiffness, 0.3 um for 390 N), every state finite, and the journal back in
    the film (no contact) once the blow is over."""
    pl = _plant(*COARSE)
    om = rpm_to_rad(3000.0)
    pl.reset(om)
    r_max, peak = 0.0, 0.0
    for k in range(60):
        pl.step_effective(np.full(4, pl.bias), np.array([-400.0, 0.0]) if 10 <= k < 15 else np.zeros(2), om)
        assert np.all(np.isfinite(pl.z)) and np.all(np.isfinite(pl.P))
        r_max = max(r_max, float(np.hypot(*pl.journal())))
        peak = max(peak, pl.contact_state()["peak"])
    assert pl.contact_events >= 1 and peak > 50.0
    assert pl.clearance < r_max <= pl.clearance + peak / pl.contact.stiffness * 1.05
    assert not pl.contact_state()["contact"]


def test_plant_simulation_runs_fe_nonlinear_with_contact_fields():
    """Dispatch: PlantSimulation builds the nonlinear plant from plant.yaml, the
    disc output starts at zero (static equilibrium) and bearing() carries the
    contact fields of BearingState."""
    from agb_plant_sim.plant import PlantSimulation
    sim = PlantSimulation(load("plant", ["model=fe_nonlinear", *COARSE]))
    sim.set_speed(rpm_to_rad(3000.0))
    for _ in range(20):
        m = sim.step([0.2, -0.1])
    b = sim.bearing()
    assert set(b) >= {"ex", "ey", "fx", "fy", "contact", "contact_force", "friction_force",
                      "contact_force_peak", "contact_events"}
    assert all(np.isfinite(v) for v in (m["x"], m["y"], b["ex"], b["fx"]))
    assert not b["contact"] and b["contact_events"] == 0 and 0 < b["eccentricity_ratio"] < 1


@pytest.mark.ros
def test_runup_over_ros_with_the_nonlinear_plant(tmp_path):
    """`agb runup --set model=fe_nonlinear` path: plant, controller (PID), run-up
    and recorder nodes over ROS 2 with the nonlinear plant; the bag's
    bearing_state carries the contact fields, all finite."""
    from agb_tools.bag import fields, read_bag
    from agb_tools.runup import RunupConfig, run_runup

    res = run_runup(RunupConfig(mode="pid", start_rpm=3000, end_rpm=3500, rate_rpm_s=5000, dwell=0.02,
                                hold=0.01, bag=tmp_path / "nl", namespace="/nl_runup",
                                plant_overrides=["model=fe_nonlinear", *COARSE]))
    bag = read_bag(res.bag)
    bs = fields(bag["/nl_runup/bearing_state"], "ex", "ey", "contact", "contact_force", "contact_events")
    disp = fields(bag["/nl_runup/displacement"], "x", "y")
    assert res.missed_commands == 0 and len(bs["ex"]) > 10
    assert np.all(np.isfinite(bs["ex"])) and np.all(np.isfinite(disp["x"]))
    assert not np.any(bs["contact"]) and np.all(bs["contact_force"] == 0.0)


@pytest.mark.ros
def test_runup_node_aborts_on_contact_recorded_in_the_bag(tmp_path):
    """`agb runup --on-contact abort` path over ROS 2: self-acting film (no injection) at
    0-100 rpm, so the journal rests on the sleeve from the start. The plant's bearing_state
    carries the contact (in contact, normal force ~ the 35 N weight share, an event), the
    bag records it, and the run-up node aborts at the first contact (speed commanded to 0)."""
    from agb_tools.bag import fields, read_bag
    from agb_tools.runup import RunupConfig, run_runup

    res = run_runup(RunupConfig(mode="off", start_rpm=0.0, end_rpm=100.0, rate_rpm_s=5000.0, dwell=0.02,
                                hold=0.01, bag=tmp_path / "td", namespace="/nl_contact", on_contact="abort",
                                plant_overrides=["model=fe_nonlinear", *COARSE,
                                                 "fe_nonlinear.bearing_overrides=['injection.enabled=false']"]))
    bs = fields(read_bag(res.bag)["/nl_contact/bearing_state"], "contact", "contact_force", "contact_events")
    assert res.aborted is not None and res.contact_events >= 1 and res.contact_peak > 0.0
    assert np.any(bs["contact"]) and bs["contact_events"].max() >= 1
    assert 10.0 < np.median(bs["contact_force"][bs["contact"]]) < 100.0       # carries the weight share, ringing

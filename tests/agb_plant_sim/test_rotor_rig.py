"""The thesis rig model from config/rotor.yaml (issue 3): mass, system modes, critical
speeds, the 269/290 Hz pair, gravity share, state space, unbalance, frequency-
dependent bearings. Pure numpy/scipy, no rclpy.

Node numbering: 0-based from the disc end; disc/sensor node 1, gas bearing node 6,
ball bearing node 15 (J4 eqs. 16, 19).
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_common.params import ParamError
from agb_plant_sim.rotor import CallableBearing, campbell, modal, unbalance_response
from agb_plant_sim.rotor.modal import undamped_frequencies
from agb_plant_sim.rotor.rig import (
    build_rig,
    gas_bearing_static_load,
    gravity_force,
    load_rig_params,
    nominal_gas_coefficients,
    state_space,
    with_gas_bearing,
)

RPM = np.pi / 30
# The rotor FE model of issue 3 as the thesis builds it (sec. 3.2): gas bearing rigidly mounted. The active
# calibration (config/calibration.yaml) may put the housing on a flexible support; that element is verified in
# tests/agb_plant_sim/test_bearing_support.py, the calibrated rig in tests/agb_tools/test_validation_scoreboard.py.
RIGID = {"gas_bearing.support.enabled": False}
SPEEDS = np.linspace(0, 12000, 25)
D0 = np.eye(2) * 250.0

# Gas-bearing coefficient sets in the range the bearing model gives (direct 3-4e6 N/m;
# anisotropic; cross-coupled with the journal-bearing sign kxy > 0 > kyx that feeds
# forward whirl, kept small enough to stay stable with the damping given).
BEARING_SETS = {
    "isotropic_3.5e6": (np.eye(2) * 3.5e6, D0),
    "nominal_yaml": None,
    "anisotropic_cross": (np.array([[3.9e6, 0.2e6], [-0.2e6, 3.1e6]]),
                          np.array([[400.0, 20.0], [20.0, 350.0]])),
}


@pytest.fixture(scope="module")
def rig():
    return build_rig(overrides=RIGID)


def _model(name):
    kd = BEARING_SETS[name]
    return build_rig(overrides=RIGID) if kd is None else build_rig(overrides=RIGID, gas_K=kd[0], gas_D=kd[1])


def energy_fractions(model, q, kgas):
    """Share of the modal potential energy in the gas film, the shaft, the ball bearing."""
    g, b = 4 * model.meta["gas_bearing_node"], 4 * model.meta["ball_bearing_node"]
    Ug = np.real(np.conj(q[g:g + 2]) @ (0.5 * (kgas + kgas.T)) @ q[g:g + 2])
    Us = np.real(np.conj(q) @ model.K_shaft @ q)
    Ub = np.real(np.conj(q[b:b + 2]) @ q[b:b + 2]) * 1e9
    tot = Ug + Us + Ub
    return Ug / tot, Us / tot, Ub / tot


# --------------------------------------------------------------------- geometry
def test_rig_geometry_and_mass(rig):
    """Shaft mass 2.04 kg within 0.5 % (issue), length 500 mm, 17 elements / 18 nodes,
    bearings and disc where the thesis puts them (0-based)."""
    assert rig.ne == 17 and rig.n_nodes == 18 and rig.ndof == 72
    assert rig.z[-1] == pytest.approx(0.500, abs=1e-9)
    assert rig.shaft_mass() == pytest.approx(2.04, rel=5e-3)
    assert rig.meta["disc_node"] == 1 and rig.meta["sensor_node"] == 1
    assert rig.meta["gas_bearing_node"] == 6 and rig.meta["ball_bearing_node"] == 15
    assert rig.od[6] == pytest.approx(0.040) and rig.od[5] == pytest.approx(0.040)  # journal
    assert rig.od[14] == pytest.approx(0.010) and rig.od[15] == pytest.approx(0.010)  # 1200 ETN9
    assert rig.discs[0].m == 1.5


def test_parameter_errors_name_the_key():
    with pytest.raises(ParamError, match="sections"):
        build_rig(overrides={"shaft.expected_length": 0.6})
    with pytest.raises(ParamError, match="disc.node"):
        build_rig(overrides={"disc.node": 40})


def test_gravity_share_at_gas_bearing(rig):
    """Two moment-free supports: the gas-bearing share is statically determinate. FE
    statics (both bearings stiff) equals the lever rule to round-off; the overhung disc
    makes the gas bearing carry slightly more than the whole weight (35.2 vs 34.7 N)."""
    W = rig.total_mass() * 9.81
    fe = gas_bearing_static_load(rig)
    st = gas_bearing_static_load(rig, method="statics")
    assert fe == pytest.approx(st, rel=1e-6)
    assert W < fe < 1.1 * W
    assert gravity_force(rig)[0::4].sum() == pytest.approx(W, rel=1e-12)


# --------------------------------------------------------------------- system modes
@pytest.mark.parametrize("name", list(BEARING_SETS))
def test_first_pair_rigid_body_on_gas_bearing_and_critical_speeds(name):
    """First pair in 110-155 Hz, backward then forward, dominated by the gas film
    (> 55 % of the modal strain energy in the film: a rigid-body mode of the thick
    disc-journal part on the gas bearing, the slender 22 mm span flexing behind it);
    both 1X crossings (critical speeds) in 7,000-8,000 rpm [J4]."""
    m = _model(name)
    Kg = m.bearings[0].coefficients(0.0)[0]
    r = modal(m, 3000 * RPM, n_modes=4)
    assert 110 < r.freq_hz[0] < r.freq_hz[1] < 155, r.freq_hz
    assert r.direction[:2] == ["B", "F"]
    for i in (0, 1):
        fg, fs, _ = energy_fractions(m, r.shapes[:, i], Kg)
        assert fg > 0.55, (i, fg)
        assert r.zeta[i] > 0
    c = campbell(m, SPEEDS, 4)
    first = [d for d in c.critical if d["mode"] in (1, 2)]
    assert [d["whirl"] for d in first] == ["B", "F"]
    for d in first:
        assert 7000 < d["rpm"] < 8000, c.critical
        assert d["freq_hz"] == pytest.approx(d["rpm"] / 60, rel=1e-5)


def test_second_pair_is_span_bending_with_disc_near_a_node(rig):
    """The next pair (~270/280 Hz with the nominal bearing; 269/290 Hz in J2) is the
    first bending mode of the slender 22 mm span between the journal and the ball
    bearing: > 60 % of the strain energy in the shaft, the largest displacement in the
    span (nodes 8-12), the disc (measurement node) near a modal node (< 25 % of the
    peak) - which is why J2 could excite/measure only modes 1-2 at the disc."""
    r = modal(rig, 3000 * RPM, n_modes=4)
    Kg = rig.bearings[0].coefficients(0.0)[0]
    assert 250 < r.freq_hz[2] < r.freq_hz[3] < 310
    assert r.direction[2:4] == ["B", "F"]
    for i in (2, 3):
        q = r.shapes[:, i]
        _, fs, _ = energy_fractions(rig, q, Kg)
        amp = np.hypot(np.abs(q[0::4]), np.abs(q[1::4]))
        assert fs > 0.6
        assert 8 <= int(np.argmax(amp[:16])) <= 12
        assert amp[1] / amp[:16].max() < 0.25


def test_thesis_frequency_quadruple_reproduced():
    """Calibration check (the two free lengths were fitted to this, see rotor.yaml):
    with direct stiffnesses that give 120 Hz in one plane and 140 Hz in the other, the
    second modes of those planes sit at 269 and 290 Hz [J2] within 1 % (the lengths
    are rounded to 0.5 mm, which moves them by < 0.5 %)."""
    m = build_rig(overrides=RIGID, gas_K=np.diag([4.85e6, 3.01e6]), gas_D=D0)
    r = modal(m, 0.0, n_modes=4)
    assert np.allclose(r.freq_hz, [120, 140, 269, 290], rtol=1e-2), r.freq_hz


def test_759_hz_investigation(rig):
    """Regression of the reported 759 Hz investigation: free-free the shaft+disc bends
    first at ~404 Hz (not 759); with both bearings pinned the first mode is the span
    (187 Hz) and the second, the bending of the overhung disc segment about the
    journal, is within 2 % of 759 Hz."""
    g, b = 4 * 6, 4 * 15
    ff = undamped_frequencies(rig)[::2]
    pp = undamped_frequencies(rig, [g, g + 1, b, b + 1])[::2]
    assert ff[0] == pytest.approx(404, rel=0.03)
    assert pp[0] == pytest.approx(187, rel=0.03)
    assert pp[1] == pytest.approx(759, rel=0.02)


def test_shaft_gyroscopics_small(rig):
    """The thesis keeps only the disc's gyroscopics; the shaft's changes the first four
    frequencies at 12 krpm by < 0.5 %."""
    nog = build_rig(overrides={**RIGID, "shaft.shaft_gyroscopics": False})
    a = modal(rig, 12000 * RPM, n_modes=4).freq_hz
    b = modal(nog, 12000 * RPM, n_modes=4).freq_hz
    assert np.all(np.abs(a / b - 1) < 5e-3)


# --------------------------------------------------------------------- frequency dependence
def test_frequency_dependent_bearing_iterated_to_own_whirl_frequency(rig):
    """Bearing stiffening with whirl frequency: each mode is solved with the bearing at
    its own Im(lambda) (self-consistent to 1e-6), differs from the synchronous solve, and
    the 1X critical speeds equal those of the synchronous bearing (at a crossing the
    whirl frequency is the spin speed)."""
    K0 = np.diag([3.8e6, 3.2e6])

    def kd(Omega, omega):
        return K0 * (1 + 0.5 * abs(omega) / (2 * np.pi * 300)), D0

    fd = CallableBearing(6, kd, "gas", frequency_dependent=True)
    sync = CallableBearing(6, lambda O, w: kd(O, O), "gas", frequency_dependent=False)
    bl_fd, bl_sync = with_gas_bearing(rig, bearing=fd), with_gas_bearing(rig, bearing=sync)
    W = 3000 * RPM
    r = modal(rig, W, bearings=bl_fd, n_modes=4)
    for lam in r.eigenvalues:
        check = modal(rig, W, omega=lam.imag, bearings=bl_fd, n_modes=8)
        assert np.min(np.abs(check.eigenvalues - lam)) < 1e-6 * abs(lam)
    rs = modal(rig, W, bearings=bl_sync, n_modes=4)
    # bearing at the own whirl (>120 Hz) is stiffer than at the 50 Hz spin: +3.9 % on mode 1
    assert np.all(r.freq_hz > rs.freq_hz * 1.02)
    c1 = campbell(rig, SPEEDS, 2, bearings=bl_fd).critical
    c2 = campbell(rig, SPEEDS, 2, bearings=bl_sync).critical
    assert len(c1) == len(c2) == 2
    for a, b in zip(c1, c2):
        assert a["rpm"] == pytest.approx(b["rpm"], rel=1e-4)


# --------------------------------------------------------------------- unbalance
def test_unbalance_response(rig):
    """Peak of the disc orbit within 2 % of a critical speed; at 300 rpm the response is
    quasi-static (K^-1 F within 0.5 %, the dynamic amplification (Omega/w1)^2 ~ 0.2 %);
    below the first critical the disc moves in phase with the unbalance (lag < 10 deg)
    and beyond the second the lag exceeds 150 deg."""
    speeds = np.linspace(300, 12000, 391)
    me = 1e-5
    u = unbalance_response(rig, speeds, me, node_in=1, node_out=1)
    crit = [d["rpm"] for d in campbell(rig, SPEEDS, 4).critical]
    peak = speeds[np.argmax(u["major_axis"])]
    assert min(abs(peak - c) / c for c in crit) < 0.02, (peak, crit)
    W = speeds[0] * RPM
    M, K, C = rig.matrices(W)
    F = np.zeros(rig.ndof, complex)
    F[4], F[5] = me * W ** 2, -1j * me * W ** 2
    qs = np.linalg.solve(K, F)
    assert abs(u["x"][0] - qs[4]) < 5e-3 * abs(qs[4])
    assert abs(u["phase_x_deg"][0]) < 10
    assert abs(u["phase_x_deg"][-1]) > 150
    assert np.all(u["minor_axis"] <= u["major_axis"] + 1e-18)


# --------------------------------------------------------------------- state space
def test_state_space_matrices(rig):
    """z = [q, q'] with 144 states; B acts on rows 72+24, 72+25 (J4 eq. 16, through
    M^-1), C reads DOFs 4-5 (J4 eq. 19); eigenvalues equal the modal solver's; a static
    +X force at the journal pushes the disc +X (overhung beyond the journal, the rotor
    levers about the ball bearing)."""
    K, D = nominal_gas_coefficients(load_rig_params())
    A, B, C = state_space(rig, 8000 * RPM, K, D)
    assert A.shape == (144, 144) and B.shape == (144, 2) and C.shape == (2, 144)
    assert np.all(B[:72] == 0)
    assert np.nonzero(C)[1].tolist() == [4, 5]
    lam = np.linalg.eigvals(A)
    r = modal(rig, 8000 * RPM, n_modes=6)
    for l in r.eigenvalues:
        assert np.min(np.abs(lam - l)) < 1e-7 * abs(l)
    G0 = -C @ np.linalg.solve(A, B)                 # static compliance, m/N
    assert G0[0, 0] > 0 and G0[1, 1] > 0
    Mq = np.linalg.solve(rig.M, np.eye(72))
    assert np.allclose(B[72:, 0], Mq[:, 24]) and np.allclose(B[72:, 1], Mq[:, 25])
    Bs = np.array([[17.0, 1.5], [0.39, 13.0]])      # J3's B* (N/V)
    _, Bv, _ = state_space(rig, 8000 * RPM, K, D, Bstar=Bs)
    assert np.allclose(Bv, B @ Bs)

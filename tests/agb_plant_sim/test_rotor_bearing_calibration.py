"""Rotor FE model + MRE gas bearing against the thesis' MEASURED rig dynamics:
the calibration in force (config/calibration.yaml, set `fitted`: the nominal
h0 = 25 um, valve law exponent n = 2.09, housing support 8.64 / 6.24 MN/m and
1160 N s/m, fitted by `agb validate calibrate` on the scoreboard's training
rows) and why the alternatives were set aside.

Operating points (thesis §4.1-4.2, J2, J3, J4):
* J4 (appendix D): run-up with 4 bar injection, 5 V bias; without control the
  disc hits the bearing wall in "the critical speed range (between 7,000 and
  8,000 rpm)" -- measured (run-up, Fig. 9 / thesis Fig. 4.6).
* Thesis Fig. 4.2 = J3 Fig. 6: four injectors, 7 bar, 5 V, 2-5 krpm; the plots
  span 120-155 Hz and 0.01-0.07.
* J3: B* at 7 bar, 0 rpm, 5 V measured quasi-statically: 17 / 13 N/V (direct),
  the force per volt that holds the rotor in place: the film's B* in series
  with the housing's support.
* Thesis §4.2, J2 Figs. 9-10 (7 bar, 2-5 krpm, 0-7 V): forward frequency falls
  and (four injectors) damping ratio rises with voltage; one bottom injector
  damps the first mode about ten times more than four.

The criticals, Fig. 4.2, J2's 0 V rows and B* are TRAINING rows of the fit
(inputs, not evidence: these tests check that the parameter files reproduce
the fit); the trends and the one-injector case were held out. Tolerances: the
thesis' own model-experiment agreement where it states one (5 % frequency,
50 % damping), otherwise stated per test. Full scoreboard: tests/
test_validation_scoreboard.py.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

bearing = pytest.importorskip("agb_plant_sim.bearing")

from agb_plant_sim.rotor import modal  # noqa: E402
from agb_plant_sim.rotor.bearing_support import condensed_impedance  # noqa: E402
from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load, with_gas_bearing  # noqa: E402

RPM = np.pi / 30
ONE = {"injection.injectors.top.open": False, "injection.injectors.left.open": False,
       "injection.injectors.right.open": False}
# the thesis' own model: nominal clearance (Tab. 2.1), linear valve law (eq. 3.8), rigid housing
NOMINAL = {"bearing.clearance": 25e-6, "discharge.voltage_exponent": 1.0}
RIGID = {"gas_bearing.support.enabled": False}


@pytest.fixture(scope="module")
def rig():
    m = build_rig()
    return m, gas_bearing_static_load(m)


@pytest.fixture(scope="module")
def rigid_rig():
    m = build_rig(overrides=RIGID)
    return m, gas_bearing_static_load(m)


def _gb(p_sup, **ov):
    return bearing.GasBearing(overrides=dict(ov, **{"injection.supply_pressure": p_sup}))


def _film(gb, W, rpm, volts=5.0):
    om = rpm * RPM
    eq = gb.equilibrium(load_x=W, omega=om, voltages=volts)
    return gb.coefficients(eq.eX, eq.eY, om, voltages=volts)


def _modes(model, rpm, c, n=4):
    return modal(model, rpm * RPM, bearings=with_gas_bearing(model, c.K, c.D), n_modes=n)


def _journal_bstar(model, c):
    sup = next((s for s in model.supports if s.bearing == "gas"), None)
    return c.B if sup is None else np.real(condensed_impedance(c.K, c.D, sup, 0.0, c.B)[1])


def _criticals(model, W, gb, speeds=np.arange(5000.0, 12001.0, 1000.0)):
    """1X crossings of the first two branches, K and D evaluated at each speed
    (synchronous) and interpolated linearly between the table speeds."""
    tab = [_film(gb, W, s) for s in speeds]
    Ks, Ds = np.array([c.K for c in tab]), np.array([c.D for c in tab])

    def g(rpm, i):
        K = np.array([[np.interp(rpm, speeds, Ks[:, a, b]) for b in (0, 1)] for a in (0, 1)])
        D = np.array([[np.interp(rpm, speeds, Ds[:, a, b]) for b in (0, 1)] for a in (0, 1)])
        r = modal(model, rpm * RPM, bearings=with_gas_bearing(model, K, D), n_modes=2)
        return r.freq_hz[i] - rpm / 60.0

    out = []
    for i in (0, 1):
        v = [g(s, i) for s in speeds]
        out += [brentq(g, speeds[k], speeds[k + 1], args=(i,), xtol=1.0)
                for k in range(len(speeds) - 1) if v[k] * v[k + 1] < 0]
    return sorted(out)


@pytest.mark.verification
def test_bstar_over_k_is_set_by_h0_and_the_valve_law(rig):
    """Why the valve law is a calibration parameter (calibrate.py): for an
    orifice (conductance G_o(u)) feeding a film (G_f ~ h^3) the pressure
    between them depends on G_o/G_f only, so B*/K = (dlnG_o/du)/(dlnG_f/dh)
    = (h0/3) n/(uT - u0), independent of the supply pressure and of the Cd
    scale (and of any support in series, tests/agb_plant_sim/test_bearing_support.py).
    The MRE (distributed pressure, gravity eccentricity) gives 0.6-1 of the
    lumped value (measured 0.69-0.87), 3.4 % / 0.4 % change for a Cd scale of
    0.5 (tolerance 5 %), and B*/K x1.9-2.0 from n = 1 to 2."""
    _, W = rig

    def ratio(**ov):
        c = _film(_gb(7.0e5, **ov), W, 0.0)
        return np.diag(c.B) / np.diag(c.K)

    for h0 in (25e-6, 36e-6):
        r1 = ratio(**{"bearing.clearance": h0, "discharge.voltage_exponent": 1.0})
        r2 = ratio(**{"bearing.clearance": h0, "discharge.voltage_exponent": 2.0})
        assert np.all((0.6 < r1 / (h0 / 15.0)) & (r1 / (h0 / 15.0) < 1.0)), (h0, r1)
        assert np.all((1.7 < r2 / r1) & (r2 / r1 < 2.3)), (h0, r2 / r1)
    rs = ratio(**{"bearing.clearance": 25e-6, "discharge.voltage_exponent": 1.0, "discharge.scale": 0.5})
    r1 = ratio(**{"bearing.clearance": 25e-6, "discharge.voltage_exponent": 1.0})
    assert np.all(np.abs(rs / r1 - 1) < 0.05), rs / r1


def test_j4_critical_speeds_at_the_4bar_design_point(rig):
    # Training row: the two 1X critical speeds (backward, forward) at 4 bar, 5 V inside
    # J4's measured 7,000-8,000 rpm. Calibrated: 7,085 / 7,577 rpm (nominal model:
    # ~9,020 / 9,730 rpm).
    model, W = rig
    crit = _criticals(model, W, _gb(4.0e5))
    assert len(crit) == 2, crit
    assert 7000 < crit[0] < crit[1] < 8000, crit
    # lightly damped without control (J4: touchdown while crossing them)
    r = _modes(model, 8000, _film(_gb(4.0e5), W, 8000))
    assert r.direction[:2] == ["B", "F"] and np.all(r.zeta[:2] < 0.1)


def test_fig42_first_pair_7bar_5V_2_to_5_krpm(rig):
    # Training rows: first pair inside the Fig. 4.2 band 120-155 Hz, backward below
    # forward, damping ratios inside 0.01-0.07. Calibrated: 127.5-127.9 / 138.2-138.5 Hz,
    # zeta 0.040 / 0.027 (nominal: 169-170 / 175-178 Hz, zeta 0.003).
    model, W = rig
    gb = _gb(7.0e5)
    for rpm in (2000, 3500, 5000):
        r = _modes(model, rpm, _film(gb, W, rpm))
        assert r.direction[:2] == ["B", "F"]
        assert 120 < r.freq_hz[0] < r.freq_hz[1] < 155, (rpm, r.freq_hz[:2])
        assert 0.01 < r.zeta[0] < 0.07 and 0.01 < r.zeta[1] < 0.07, (rpm, r.zeta[:2])


def test_j3_actuator_sensitivity(rig):
    # Training row: J3's measured B* direct terms 17 / 13 N/V within 25 % (the
    # scoreboard's band), as the journal sees them through the housing. Calibrated:
    # film 34.4 / 34.0 N/V, through the housing 14.5 / 12.1 N/V (-15 / -7 %).
    # The model has no reason for Bxx != Byy at 0 rpm beyond the gravity
    # eccentricity and the support's anisotropy.
    model, W = rig
    B = _journal_bstar(model, _film(_gb(7.0e5), W, 0.0))
    assert B[0, 0] == pytest.approx(17.0, rel=0.25) and B[1, 1] == pytest.approx(13.0, rel=0.25)
    assert abs(B[0, 1]) < 0.1 * B[0, 0] and abs(B[1, 0]) < 0.1 * B[1, 1]


def _trend(rig):
    model, W = rig
    gb = _gb(7.0e5)
    return [_modes(model, 3000, _film(gb, W, 3000, v)) for v in (0.0, 5.0, 7.0)]


@pytest.fixture(scope="module")
def trend(rig):
    return _trend(rig)


def test_forward_frequency_falls_with_voltage_at_7bar(trend):
    # Held out: thesis §4.2 / J2 Fig. 9, four injectors, 7 bar: the forward frequency
    # falls as the voltage rises ("reduction of the fluid film stiffness"). 3 krpm,
    # 0 / 5 / 7 V: 141.8 / 138.3 / 132.2 Hz.
    fF = [r.freq_hz[1] for r in trend]
    assert fF[0] > fF[1] > fF[2], fF


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="zeta_1 0.0437 / 0.0408 / 0.0939 at 0 / 5 / 7 V (3 krpm) vs rising: from 0 "
                   "to 5 V the nominal-clearance film's own damping falls (Dxx 1127 -> 509 N s/m, "
                   "test_bearing_thesis) and the housing damper carries the mode; it rises above 5 V")
def test_first_mode_damping_rises_with_voltage_at_7bar(trend):
    # Thesis §4.2 case B: "the higher the piezoactuator input voltage, the higher the
    # damping ratio", four injectors, 7 bar: every step 0 -> 5 -> 7 V.
    z1 = [r.zeta[0] for r in trend]
    assert z1[0] < z1[1] < z1[2], z1


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="x15.5 (zeta_1 0.63 vs 0.041 at 3 krpm, calibration 'fitted') vs "
                   "'ten-fold' (7.1-14.1): the one-bottom-injector film at 5 V damps the first mode slightly too "
                   "much (the fit used four injectors only)")
def test_one_bottom_injector_damps_the_first_mode_ten_times_more(rig):
    # Thesis §4.2 "By using one single injector positioned at the bearing bottom,
    # the damping ratio associated with the first mode shape can be increased
    # ten-fold when compared to 4 injectors" (7 bar, 5 V). "About ten" = closer to
    # 10 than to 5 or 20 on the 1-2-5 series: 7.1 .. 14.1 (two-sided).
    model, W = rig
    four = _modes(model, 3000, _film(_gb(7.0e5), W, 3000))
    one = _modes(model, 3000, _film(_gb(7.0e5, **ONE), W, 3000))
    assert one.freq_hz[0] < four.freq_hz[0]
    assert 7.1 < one.zeta[0] / four.zeta[0] < 14.1


def test_thesis_nominal_model_misses_every_measured_target(rigid_rig):
    # Why the thesis' own model (25 um, linear valve law, rigid housing) is not the rig
    # model: critical speeds ~9,000-9,700 rpm at 4 bar, first pair 169/176 Hz at 7 bar,
    # B* +31 / +78 %.
    model, W = rigid_rig
    crit = _criticals(model, W, _gb(4.0e5, **NOMINAL), speeds=np.arange(7000.0, 11001.0, 1000.0))
    assert min(crit) > 8500, crit
    gb7 = _gb(7.0e5, **NOMINAL)
    assert _modes(model, 3000, _film(gb7, W, 3000)).freq_hz[0] > 160
    assert _film(gb7, W, 0.0).B[1, 1] > 1.5 * 13.0


def test_discharge_scale_alternative_fails_j4(rigid_rig):
    # A single-parameter candidate of the first calibration: at the nominal model,
    # scaling every Cd (flow) by 0.3 brings B* to ~12 / 11 N/V, but contradicts the J1
    # CFD flows (which fix the scale to 0.65-0.9), leaves B*/K unchanged (see above)
    # AND leaves the 4-bar critical speeds at ~8,540 / 8,930 rpm, outside J4's
    # 7,000-8,000 rpm.
    model, W = rigid_rig
    crit = _criticals(model, W, _gb(4.0e5, **NOMINAL, **{"discharge.scale": 0.3}),
                      speeds=np.arange(7000.0, 11001.0, 1000.0))
    assert min(crit) > 8000, crit

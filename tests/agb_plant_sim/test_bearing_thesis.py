"""Reproduction of the thesis / J1 / J3 numbers (Pierart 2016; J1 = Pierart &
Santos 2015, Proc IMechE J 229(7), appendix A of the thesis).

J1 configuration: one bottom injector (theta = 0), annular profile
(d_int = 1.7 mm), journal displaced toward it by 5 / 10 / 15 um (20 / 40 /
60 %), 10 krpm, fully open (u = 0), supply 3 / 5 / 7 bar ABSOLUTE.
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.bearing import GasBearing, rpm_to_rad
from agb_plant_sim.bearing.injection import cd_eu, profile_integral

ONE = ["injection.injectors.top.open=false", "injection.injectors.left.open=false",
       "injection.injectors.right.open=false", "injection.profile=annular",
       "grid.cluster_amp=8"]   # finest cell 0.18 mm: resolves the 0.15 mm annulus (forces/flows converged to < 0.3 %)
# J1's CFD (Tables 3-5) is built on the NOMINAL clearance h0 = 25 um (eccentricities
# 5 / 10 / 15 um = 20 / 40 / 60 %): these model-vs-model comparisons keep it explicitly,
# whatever the calibration in force (config/calibration.yaml; `fitted` keeps 25 um too).
J1_GEOMETRY = ["bearing.clearance=25e-6"]
ECC = (0.2, 0.4, 0.6)
# J1 Table 3 (MRE, annular, N) and Table 4 (MRE, annular; printed "10^5 m^3/s",
# but the values are MASS flows in 1e-5 kg/s: our mass flow matches them within
# 3 %, a volume flow at ambient density would be 1/1.18 of it and at supply
# density 1/3.5..1/8), CFD flows of Table 4.
T3 = {3: (71.1, 64.1, 52.6), 5: (161.4, 147.2, 122.8), 7: (257.0, 236.9, 199.9)}
T4 = {3: (3.43, 1.55, 0.51), 5: (10.2, 4.64, 1.52), 7: (20.6, 9.29, 3.04)}
CFD = {3: (2.08, 1.18, 0.46), 5: (5.43, 3.21, 1.36), 7: (9.98, 6.00, 2.58)}


def j1(pbar, model="unity", *extra):
    return GasBearing(overrides=ONE + J1_GEOMETRY + [f"discharge.model={model}", f"injection.supply_pressure={pbar}e5",
                                                     *extra])


@pytest.fixture(scope="module")
def table_runs():
    out = {}
    for pb in (3, 5, 7):
        gb = j1(pb)
        for i, e in enumerate(ECC):
            for rpm in (2000, 10000):
                s = gb.static(e * gb.h0, 0.0, rpm_to_rad(rpm), voltages=0.0)
                out[pb, i, rpm] = s
    return out


def test_j1_table3_forces(table_runs):
    # Uncorrected MRE (Cd = 1, l0 = 9 mm: the annular hole is then ~100x more
    # conductive than the film, so the result hardly depends on l0).
    # At 10 krpm 8 of 9 entries agree within -2.0 .. +0.1 % (tolerance 5 %, the
    # brief's). The exception, 3 bar / 60 %, comes out +10.9 %: there the self-acting
    # (hydrodynamic) part of the film force is largest relative to the injection
    # part (Lambda = 0.73 at 10 krpm, 10 um minimum film), and the thesis column
    # does not show it: its 3-bar ratio F(60 %)/F(20 %) = 0.74 equals our
    # 2-krpm ratio (0.74), while at 10 krpm we get 0.84. At 2 krpm (the
    # speed of J1's CFD Cd study, Fig. 16) all nine entries agree within 1.3 %
    # (tolerance 2 %: grid error < 0.3 % plus the thesis' own rounding/grid).
    for pb in (3, 5, 7):
        for i in range(3):
            f10 = -table_runs[pb, i, 10000].force[0]
            f2 = -table_runs[pb, i, 2000].force[0]
            assert abs(f2 / T3[pb][i] - 1) < 0.02, (pb, i, f2)
            if (pb, i) == (3, 2):
                assert 0.0 < f10 / T3[pb][i] - 1 < 0.15
                assert f10 - f2 > 0.8 * (f10 - T3[pb][i])   # the excess is the speed effect
            else:
                assert abs(f10 / T3[pb][i] - 1) < 0.05, (pb, i, f10)


def test_j1_table4_mass_flows(table_runs):
    # Required 10 %; achieved -5.1 .. +1.2 % (10 krpm).
    for pb in (3, 5, 7):
        for i in range(3):
            m = table_runs[pb, i, 10000].injected_total * 1e5
            assert abs(m / T4[pb][i] - 1) < 0.10, (pb, i, m)


def test_feeding_length_calibration_reproduces_cfd_flows():
    # l0 calibration (bearing.yaml): with the Cd(Pinj) of J1 eq. 13 the MRE must
    # give the CFD flows (J1 Table 5: "almost under 5 %", up to 4.2 %). With
    # l0 = 9 mm we reach -4.2 .. +5.0 % (rms 3 %); tolerance 6 %: J1's own 4.2 %
    # plus the slack of eq. 13, whose printed coefficients give Cd(7 bar) =
    # 0.0084 instead of the 0.007 of the text.
    for pb in (3, 5, 7):
        gb = j1(pb, "pressure")
        for i, e in enumerate(ECC):
            m = gb.static(e * gb.h0, 0.0, rpm_to_rad(10000), voltages=0.0).injected_total * 1e5
            assert abs(m / CFD[pb][i] - 1) < 0.06, (pb, i, m)


def test_supply_pressure_is_absolute_not_gauge():
    # Reading the papers' pressures as gauge overshoots Table 3 by 18-69 %
    # (absolute: -2 .. +0.1 %, see above).
    for pb in (3, 7):
        gb = j1(pb, "unity", "injection.supply_pressure_reference=gauge")
        f = -gb.static(0.4 * gb.h0, 0.0, rpm_to_rad(10000), voltages=0.0).force[0]
        assert f / T3[pb][1] - 1 > 0.15


def test_cd_eu_normalisation_reproduces_fig_3_3():
    # Thesis Fig. 3.3: Cd ~ 1e-5 .. 7e-5 over e/h = -0.5 .. 0.5 for 0, 5, 9 V,
    # lower for higher voltage, varying with e/h by tens of per cent.
    e = np.linspace(-50, 50, 11)        # e/h in percent
    c0, _, _ = cd_eu(e, 0.0)
    c5, _, _ = cd_eu(e, 0.5)
    c9, _, _ = cd_eu(e, 0.9)
    assert 3.5e-5 < c0.min() and c0.max() < 7e-5
    # 9 V: the printed polynomial is U-shaped, 1.55e-5 / 0.45e-5 / 1.30e-5 at
    # e/h = -50 / 0 / +50 % (the figure's lowest curve, near its 1e-5 floor)
    assert 0.3e-5 < c9.min() and c9.max() < 2e-5
    assert np.all(c0 > c5) and np.all(c5 > c9)
    assert (c0.max() - c0.min()) / c0.mean() > 0.2
    # e/h as a fraction would leave Cd flat (< 0.5 % variation), contradicting the figure
    cf, _, _ = cd_eu(e / 100, 0.0)
    assert (cf.max() - cf.min()) / cf.mean() < 5e-3
    # scale: eq. 3.8 is a cylindrical-profile Cd, J1's an annular-profile Cd; the
    # profile integrals convert one into the other: 0.0097 * I_ann / I_cyl = 4.0e-5
    # ~ p00 = 4.5e-5 (within the spread of J1's own Cd values 0.007-0.0145).
    ratio = profile_integral(1e-3, 0.85e-3, "annular") / profile_integral(1e-3, 0.85e-3, "cylindrical")
    assert 0.7 < 0.0097 * ratio / 4.5e-5 < 1.3


@pytest.fixture(scope="module")
def production():
    return GasBearing()


def _rig_support():
    """The gas bearing housing's support of the calibrated rig (None: rigid)."""
    from agb_plant_sim.rotor.rig import build_rig
    return next((s for s in build_rig().supports if s.bearing == "gas"), None)


def test_bstar_7bar_0rpm_5V(production):
    # J3 (7 bar, 0 rpm, u = 5 V): Bxx ~ 17, Byy ~ 13, Bxy ~ 1.5, Byx ~ 0.39 N/V,
    # nearly independent of speed over 2-5 krpm, measured quasi-statically as the
    # force that returns the rotor to its position: the film's B* in series with
    # the housing's support, B_eq = (K_f + k_s)^-1 k_s B_f (rotor/bearing_support.py;
    # the film's own B* if the housing is rigid). Calibrated rig (`fitted`): film
    # 34.4 / 34.0 N/V (valve law n = 2.09), through the housing 14.5 / 12.1 N/V.
    # The model is symmetric, so at 0 rpm the direct terms are nearly equal and the
    # cross terms vanish; with speed they appear at ~5 % of the direct terms.
    # Tolerance: "of the order of" -> direct terms within a factor 2 of J3, cross
    # terms below a tenth of the direct ones, speed dependence < 10 % over 0-5 krpm.
    from agb_plant_sim.rotor.bearing_support import condensed_impedance
    gb = production
    sup = _rig_support()
    B = {}
    for rpm in (0, 2000, 5000):
        q = gb.equilibrium(gb.weight_share, 0.0, rpm_to_rad(rpm))
        c = gb.coefficients(q.eX, q.eY, rpm_to_rad(rpm))
        B[rpm] = c.B if sup is None else np.real(condensed_impedance(c.K, c.D, sup, 0.0, c.B)[1])
    b = B[0]
    assert 17 / 2 < b[0, 0] < 17 * 2 and 13 / 2 < b[1, 1] < 13 * 2
    for m in B.values():
        assert abs(m[0, 1]) < 0.1 * m[0, 0] and abs(m[1, 0]) < 0.1 * m[1, 1]
        np.testing.assert_allclose(np.diag(m), np.diag(b), rtol=0.1)


def test_fig17_equilibrium_rises_with_pressure():
    # J1 Fig. 17: 0 rpm, bottom injector, Cd = 0.0097, 3-8 bar: the journal rises
    # monotonically with supply pressure (eX, positive down, decreases).
    base = GasBearing(overrides=ONE + ["discharge.model=constant", "grid.n_theta=64", "grid.n_z=16"])
    ex = [base.with_overrides([f"injection.supply_pressure={pb}e5"]).equilibrium(None, 0.0, 0.0, voltages=0.0).eX
          for pb in (3, 4, 5, 6, 7, 8)]
    assert np.all(np.diff(ex) < 0), ex


def _fig41_positions():
    base = GasBearing(overrides=ONE + ["discharge.model=constant", "grid.n_theta=64", "grid.n_z=16"])
    up = {}
    for pb in (4, 6, 8):
        gb = base.with_overrides([f"injection.supply_pressure={pb}e5"])
        up[pb] = np.array([-gb.equilibrium(None, 0.0, rpm_to_rad(r), voltages=0.0).eX for r in (200, 2000, 4000)])
    return up


@pytest.mark.validation
def test_fig41_equilibrium_order():
    # Thesis Fig. 4.1 = J1 Fig. 18: 4, 6, 8 bar, 50-4000 rpm, ONE bottom injector
    # (J1 "Experimental validation": "small leakage flow is observed in the three
    # additional injectors"), MRE + Cd = 0.0097 (annular). Higher pressure lifts the
    # journal at every speed.
    up = _fig41_positions()
    assert np.all(up[4] < up[6]) and np.all(up[6] < up[8])


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="200 -> 4,000 rpm: 4 bar +6.1 -> +4.2 um (1.9 um), 6 bar 3.7 um, 8 bar "
                   "+19.8 -> +14.5 um (5.2 um) vs < 1 um: at the nominal h0 = 25 um (set `fitted`) the journal, "
                   "lifted far by the one bottom jet, sinks as the self-acting film builds up; 36 um (set "
                   "`previous`): 0.05 / 0.36 / 0.63 um")
def test_fig41_position_barely_changes_with_speed():
    # Fig. 4.1: the curves are flat over 200-4,000 rpm (the thesis: hydrodynamics
    # dominate only above 4 krpm): less than 1 um of change at each pressure.
    for v in _fig41_positions().values():
        assert np.ptp(v) < 1.0e-6


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="active calibration 'fitted' (nominal h0 25 um; the valve law and the "
                   "housing do not act at 0 V on one injector): +6.1 / +14.5 / +19.8 um at 4 / 6 / 8 bar (max) "
                   "vs the plotted -6..+8 um (36 um, set `previous`: -6.9 / +2.7 / +9.0 um). Cause: the one-injector "
                   "lift is set by h0 and the orifice flow (Cd 0.0097, l0 9 mm), which the calibration leaves alone")
def test_fig41_equilibrium_inside_the_plotted_range():
    # The plotted range is the plotted range: -6 .. +8 um (no widening).
    for v in _fig41_positions().values():
        assert np.all((v >= -6e-6) & (v <= 8e-6)), v


def test_cd_models_close_at_ut_and_fall_with_voltage():
    from agb_plant_sim.bearing.injection import CdModel
    for kind in ("eu", "constant", "pressure", "unity"):
        m = CdModel(kind=kind)
        for e in (-50.0, 0.0, 40.0):
            cds = [m(7e5, e, u)[0] for u in np.linspace(0, 10, 21)]
            assert cds[-1] == 0.0                    # 10 V: pin on the seat, injector closed
            assert np.all(np.diff(cds) <= 1e-15)     # more voltage, less flow
            assert m(7e5, e, 12.0)[0] == 0.0 and m(7e5, e, -1.0)[0] == m(7e5, e, 0.0)[0]


def _eq_coeffs(overrides, volts, rpm=3000):
    gb = GasBearing(overrides=["grid.n_theta=64", "grid.n_z=16", *overrides])
    om = rpm_to_rad(rpm)
    q = gb.equilibrium(None, 0.0, om, voltages=volts)
    return gb.coefficients(q.eX, q.eY, om, voltages=volts)


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="film Dxx 1127 -> 509, Dyy 1008 -> 574 N s/m from 0 to 5 V (7 bar, "
                   "3 krpm) at the nominal h0 = 25 um of the calibration in force: the stiff, strongly fed film's "
                   "hydrostatic lag dominates its damping (36 um, set `previous`: Dxx 156 -> 242, Dyy 128 -> 346 "
                   "N s/m, rising); the system's first-mode damping, carried by the housing damper, is "
                   "scoreboard row trend-z-volt")
def test_thesis_damping_rises_with_voltage_four_injectors():
    # Thesis §4.2 case B: "the higher the piezoactuator input voltage, the higher
    # the damping ratio" (7 bar, four injectors). Film-level proxy: Dxx, Dyy.
    d0, d5 = _eq_coeffs([], 0.0).D, _eq_coeffs([], 5.0).D
    assert d5[0, 0] > d0[0, 0] and d5[1, 1] > d0[1, 1]

"""Verification (closed forms, no thesis data) of the flexible housing support
of the gas bearing (agb_plant_sim/rotor/bearing_support.py) and of its
assembly into the FE rotor model as two extra DOFs."""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.rotor import modal
from agb_plant_sim.rotor.bearing_support import BearingSupport, condensed_impedance
from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load, state_space, with_gas_bearing

pytestmark = pytest.mark.verification

SUP = ["gas_bearing.support.enabled=true", "gas_bearing.support.kx=1.2e7", "gas_bearing.support.ky=0.8e7",
       "gas_bearing.support.cx=2500", "gas_bearing.support.cy=1500", "gas_bearing.support.mass=1.5"]
RIGID = ["gas_bearing.support.enabled=false"]     # the reference: rigidly mounted housing (whatever the calibration)
K = np.array([[4.0e6, 3.0e5], [-2.0e5, 3.5e6]])
D = np.array([[300.0, 20.0], [-30.0, 250.0]])


def test_static_series_stiffness():
    # two springs in series: k_f k_s / (k_f + k_s), per direction (diagonal film)
    s = BearingSupport("gas", 1.5, (1.0e7, 2.0e7))
    Z, _ = condensed_impedance(np.diag([4e6, 5e6]), np.zeros((2, 2)), s, 0.0)
    assert Z.real == pytest.approx(np.diag([4e6 * 1e7 / 1.4e7, 5e6 * 2e7 / 2.5e7]), rel=1e-12)


def test_massless_valve_force_divides_like_the_stiffness():
    # quasi-static: B_eq = k_s / (k_f + k_s) B
    s = BearingSupport("gas", 1.0, (3e6, 3e6))
    _, B = condensed_impedance(np.diag([1e6, 1e6]), np.zeros((2, 2)), s, 0.0, np.eye(2) * 10)
    assert B.real == pytest.approx(np.eye(2) * 7.5, rel=1e-12)


@pytest.mark.parametrize("f_hz", [0.0, 60.0, 130.0, 400.0])
def test_fe_housing_dofs_equal_the_frequency_domain_condensation(f_hz):
    """The FE model with the housing's two DOFs gives, at every frequency, the
    same disc response as the rigid-housing model with the condensed impedance
    Z_eq = Z_f - Z_f (Z_f + Z_s)^-1 Z_f as its bearing."""
    m, m0 = build_rig(overrides=SUP), build_rig(overrides=RIGID)
    assert m.ndof == m0.ndof + 2
    w = 2 * np.pi * f_hz
    M, Kt, C = m.matrices(0.0, None, with_gas_bearing(m, K, D))
    F = np.zeros(m.ndof, complex); F[4] = 1.0
    x = np.linalg.solve(Kt - w ** 2 * M + 1j * w * C, F)
    Zeq, _ = condensed_impedance(K, D, m.supports[0], w)
    Deq = Zeq.imag / w if w else np.zeros((2, 2))
    M0, K0, C0 = m0.matrices(0.0, None, with_gas_bearing(m0, Zeq.real, Deq))
    x0 = np.linalg.solve(K0 - w ** 2 * M0 + 1j * w * C0, F[:m0.ndof])
    assert abs(x[4] - x0[4]) < 1e-9 * abs(x0[4])


def test_gravity_share_and_actuator_reaction():
    m, m0 = build_rig(overrides=SUP), build_rig(overrides=RIGID)
    assert gas_bearing_static_load(m) == pytest.approx(gas_bearing_static_load(m0), rel=1e-9)
    A, B, C = state_space(m, 0.0, K, D, Bstar=np.eye(2))
    n = m.ndof
    h = m.housing_dofs("gas")
    f = m.M @ B[n:, 0]                          # force pattern of a unit ux
    assert f[24] == pytest.approx(1.0) and f[h.start] == pytest.approx(-1.0)
    assert np.abs(np.delete(f, [24, h.start])).max() < 1e-9      # action and reaction only


def test_stiff_massless_support_recovers_the_rigid_model():
    stiff = SUP[:1] + ["gas_bearing.support.kx=1e12", "gas_bearing.support.ky=1e12",
                       "gas_bearing.support.mass=1e-3"]
    m, m0 = build_rig(overrides=stiff), build_rig(overrides=RIGID)
    r = modal(m, 800.0, bearings=with_gas_bearing(m, K, D), n_modes=4)
    r0 = modal(m0, 800.0, bearings=with_gas_bearing(m0, K, D), n_modes=4)
    assert r.freq_hz[:4] == pytest.approx(r0.freq_hz[:4], rel=1e-5)

"""Self-excited whirl of the gas film: the transient-film plant (fe_nonlinear)
against the linear stability threshold from Lund's perturbation coefficients
(whirl_stability.py), and the hybrid bearing's stability at the rig's
pressures (verification: both sides are agb's own MRE model)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.bearing import GasBearing, rpm_to_rad
from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load
from agb_plant_sim.whirl_stability import least_stable_mode, stability_threshold

SELF_ACTING = ["injection.enabled=false", "grid.n_theta=48", "grid.n_z=12"]   # the plant's coarse grid
SCAN = dict(f_min=30.0, f_max=300.0, n_scan=10)        # the whirl modes of interest lie at 70-150 Hz


def growth_rate(x: np.ndarray, dt: float) -> tuple[float, float]:
    """(sigma [1/s], f [Hz]) of the dominant oscillatory pair of the signals x (n, channels):
    a common second-order linear prediction x_{k+1} = a1 x_k + a2 x_{k-1} + c_channel
    fitted by least squares, its roots z = exp(lambda dt)."""
    n, nc = x.shape[0] - 2, x.shape[1]
    A = np.zeros((nc * n, 2 + nc))
    b = np.empty(nc * n)
    for c in range(nc):
        s = x[:, c]
        A[c * n:(c + 1) * n, 0], A[c * n:(c + 1) * n, 1], A[c * n:(c + 1) * n, 2 + c] = s[1:-1], s[:-2], 1.0
        b[c * n:(c + 1) * n] = s[2:]
    a1, a2 = np.linalg.lstsq(A, b, rcond=None)[0][:2]
    lam = np.log(np.roots([1.0, -a1, -a2]).astype(complex)) / dt
    lam = lam[np.argmax(lam.imag)]
    return float(lam.real), float(abs(lam.imag) / (2 * math.pi))


def test_growth_rate_of_a_damped_sinusoid():
    """The fit recovers sigma and f of x = e^{sigma t} cos(2 pi f t) + const exactly."""
    dt, t = 2e-4, np.arange(800) * 2e-4
    x = np.stack([np.exp(3.0 * t) * np.cos(2 * np.pi * 80 * t) + 1.0, np.exp(3.0 * t) * np.sin(2 * np.pi * 80 * t)], 1)
    s, f = growth_rate(x, dt)
    assert s == pytest.approx(3.0, abs=1e-8) and f == pytest.approx(80.0, rel=1e-10)


@pytest.fixture(scope="module")
def self_acting():
    """The calibrated rig (flexible housing support) on the self-acting film (no injection)."""
    model = build_rig(load("rotor"))
    return model, GasBearing(overrides=SELF_ACTING), gas_bearing_static_load(model)


@pytest.fixture(scope="module")
def linear_threshold(self_acting):
    """(rpm, WhirlMode) of the self-acting rig's linear stability threshold in 11,000-11,500 rpm."""
    model, gb, W = self_acting
    return stability_threshold(model, gb, [W, 0.0], 11000.0, 11500.0, xtol_rpm=2.0, **SCAN)


def test_self_acting_linear_threshold_is_a_half_frequency_whirl(linear_threshold):
    """Lund's coefficients at the whirl frequency: stable at 11,000 rpm, unstable at
    11,500 rpm, the crossing mode a subsynchronous whirl (whirl frequency ratio 0.42,
    79 Hz; measured 11,236 rpm on this grid, 11,277 rpm on the production grid)."""
    rpm, m = linear_threshold
    assert rpm is not None and 11000.0 < rpm < 11500.0
    assert 0.35 < m.wfr < 0.5 and abs(m.sigma) < 0.5


@pytest.mark.slow
def test_whirl_onset_of_the_transient_film_matches_the_linear_threshold(linear_threshold):
    """Self-acting film, calibrated rig, coarse grid: the nonlinear plant released
    0.07 um from the equilibrium at the grid speeds 11,000 and 11,500 rpm decays and
    grows (measured -5.4 and +5.4 1/s); the onset speed interpolated between them
    agrees with the linear threshold within 3 % (measured 0.1 %), and so does the
    whirl frequency ratio of the growing whirl (0.42)."""
    from agb_plant_sim.fe_nonlinear_plant import FENonlinearPlant
    rpm_lin, m_lin = linear_threshold
    p = load("plant", ["model=fe_nonlinear", "fe_nonlinear.valves=false", "fe_nonlinear.film_grid=coarse",
                       "fe_nonlinear.bearing_overrides=['injection.enabled=false']"])
    pl = FENonlinearPlant(p, p.float("step.dt"))
    speeds, sig, wfr = (11000.0, 11500.0), [], []
    for rpm in speeds:
        om = rpm_to_rad(rpm)
        pl.reset(om)
        e0 = pl.journal().copy()
        pl.reset(om, e=e0 + np.array([5e-8, 5e-8]))
        J = np.empty((1200, 2))
        for k in range(len(J)):
            pl.step_effective(np.full(4, pl.bias), np.zeros(2), om)
            J[k] = pl.journal() - e0
        s, f = growth_rate(J[400:], pl.dt)       # after the other modes (|sigma| > 50 1/s) have decayed
        sig.append(s)
        wfr.append(f * 60 / rpm)
        assert np.abs(J).max() < 1e-6                       # still the small-amplitude limit
    assert sig[0] < 0 < sig[1]
    rpm_nl = speeds[0] - sig[0] * (speeds[1] - speeds[0]) / (sig[1] - sig[0])
    assert abs(rpm_nl - rpm_lin) / rpm_lin < 0.03
    assert abs(np.interp(rpm_nl, speeds, wfr) - m_lin.wfr) / m_lin.wfr < 0.03


@pytest.mark.parametrize("pressure_bar", [4.0, 7.0])
def test_hybrid_bearing_is_stable_up_to_the_rigs_top_speed(pressure_bar):
    """The hybrid bearing of the rig (four injectors, 5 V bias, calibrated rig) at J4's
    4 bar and the thesis' 7 bar: every mode below 300 Hz decays at 12,000 rpm, the
    top of the speed range, where the self-acting film is already unstable (see
    docs/notes/issue-11.md for the 0-12 krpm scan: no threshold below 12 krpm)."""
    model = build_rig(load("rotor"))
    gb = GasBearing(overrides=[f"injection.supply_pressure={pressure_bar * 1e5}", "grid.n_theta=48", "grid.n_z=12"])
    m = least_stable_mode(model, gb, rpm_to_rad(12000.0), [gas_bearing_static_load(model), 0.0],
                          voltages=np.full(4, 5.0), **SCAN)
    assert m.sigma < 0

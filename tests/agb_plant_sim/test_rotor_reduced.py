"""Reduced-basis rotor analyses (issue 10): the fixed Ritz basis of rotor/reduced.py
against the full 144-state solve. Pure numpy/scipy, no rclpy, nothing timed.

Reference: the full first-order eigen-solution of the same assembled model (verification,
self-consistency). Threshold: the issue asks for the first 8 modes within 0.1 % of the
full solve; the check's bound (DEFAULT_TOL = 1e-4) must hold it with margin, and every
reported bound must be at least the actual error (it is an upper bound to first order).
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.rotor import CallableBearing, LinearBearing, RotorModel, TableBearing, annular_disc, campbell, modal
from agb_plant_sim.rotor.reduced import DEFAULT_TOL, ReducedBasisError, ReducedRotor
from agb_plant_sim.rotor.rig import build_rig, with_gas_bearing

RPM = np.pi / 30
SPEEDS = np.linspace(0, 12000, 25)
SPEC = 1e-3                     # issue 10: first 8 modes within 0.1 % of the full solve
# round-off of the full 144-state reference itself: eps ||A|| / |lambda| with ||A|| ~ the
# square of the highest FE frequency (~1e5 Hz) is ~1e-8 relative on the first modes; the
# bound is compared with the actual error only above this
REF_ROUNDOFF = 1e-7


def _table_bearing():
    """Speed-dependent, anisotropic, cross-coupled film (the range the MRE model spans:
    direct 2-7e6 N/m, cross terms of the journal-bearing sign, damping 150-400 N s/m)."""
    W = SPEEDS * RPM
    s = W / W[-1]
    K = np.empty((W.size, 2, 2))
    D = np.empty((W.size, 2, 2))
    K[:, 0, 0], K[:, 1, 1] = 3.9e6 + 3e6 * s, 3.1e6 + 2e6 * s ** 2
    K[:, 0, 1], K[:, 1, 0] = 0.4e6 * s, -0.4e6 * s
    D[:, 0, 0], D[:, 1, 1] = 400 - 200 * s, 350 - 150 * s
    D[:, 0, 1] = D[:, 1, 0] = 20.0
    return TableBearing(6, W, K, D, name="gas")


BEARINGS = {
    "nominal_yaml": None,
    "isotropic_soft_1e5": (np.eye(2) * 1e5, np.eye(2) * 50.0),
    "stiff_1e9": (np.eye(2) * 1e9, np.eye(2) * 1e3),
    "anisotropic_cross": (np.array([[3.9e6, 0.2e6], [-0.2e6, 3.1e6]]),
                          np.array([[400.0, 20.0], [20.0, 350.0]])),
    "table_over_speed": "table",
}


# the rotor as the thesis builds it (rigidly mounted gas bearing), whatever the calibration in force;
# the flexible housing support of config/calibration.yaml has its own test below
RIGID = {"gas_bearing.support.enabled": False}


def _rig(name):
    kd = BEARINGS[name]
    if kd is None:
        return build_rig(overrides=RIGID)
    if kd == "table":
        return build_rig(overrides=RIGID, gas_bearing=_table_bearing())
    return build_rig(overrides=RIGID, gas_K=kd[0], gas_D=kd[1])


@pytest.fixture(scope="module")
def rig():
    return build_rig(overrides=RIGID)


def _rel_err(lam, ref):
    return np.abs(lam - ref) / np.abs(ref)


# --------------------------------------------------------------------- basis
def test_basis_is_mass_orthonormal_and_projects_the_model(rig):
    """T^T M T = I; the reduced K, C equal T^T K T, T^T C T of the full model at any
    speed; rows/expand agree with T; the complement has no motion at the bearing DOFs."""
    rr = ReducedRotor(rig, 8)
    assert rr.r < rig.ndof // 3
    assert np.allclose(rr.T.T @ rig.M @ rr.T, np.eye(rr.r), atol=1e-12)
    W = 7000 * RPM
    _, K, C = rig.matrices(W)
    Kr, Cr = rr.matrices(W)
    assert np.allclose(Kr, rr.T.T @ K @ rr.T, rtol=1e-12, atol=1e-9 * np.abs(Kr).max())
    assert np.allclose(Cr, rr.T.T @ C @ rr.T, rtol=1e-12, atol=1e-12 * np.abs(Cr).max())
    dofs = [4 * rig.meta["disc_node"], 4 * rig.meta["disc_node"] + 1]
    q = np.arange(rr.r, dtype=float)
    assert np.allclose(rr.rows(dofs) @ q, rr.expand(q)[dofs], rtol=1e-13, atol=0)
    assert set(rr.dofs) == {24, 25, 60, 61}               # gas (node 6) and ball (node 15)
    assert rr.w_gap > 2 * np.pi * 1677                    # above the 8th mode
    assert ReducedRotor.of(rig, 8) is ReducedRotor.of(rig, 8)


@pytest.mark.parametrize("name", list(BEARINGS))
def test_first_8_modes_within_spec_and_bound_holds(name):
    """Over 0-12,000 rpm, for soft, stiff, anisotropic cross-coupled and speed-dependent
    bearings: every mode passes the check (bound <= DEFAULT_TOL, 10x under the 0.1 % of
    the issue), the actual error of all 8 modes is under 0.1 %, the bound is at least
    the actual error (where that is above round-off), and the whirl directions agree."""
    m = _rig(name)
    rr = ReducedRotor.of(m, 8)
    got = rr.modes_many(SPEEDS * RPM, 8)
    worst = 0.0
    for k, rpm in enumerate(SPEEDS):
        assert got[k] is not None, f"check failed at {rpm} rpm ({name})"
        lam, shapes, est, _ = got[k]
        full = modal(m, rpm * RPM, n_modes=8)
        err = _rel_err(lam, full.eigenvalues)
        worst = max(worst, err.max())
        assert np.all(est <= DEFAULT_TOL)
        big = err > REF_ROUNDOFF
        assert np.all(est[big] >= err[big]), (rpm, est, err)
        if rpm > 0:                                       # planar at standstill
            red = modal(m, rpm * RPM, n_modes=8, method="reduced")
            assert red.method == "reduced"
            assert red.direction == full.direction
    assert worst < SPEC


def test_reduced_modal_matches_full_and_falls_back_when_the_check_fails(rig):
    """modal(method="reduced") gives the full solve's modes to 0.1 % with method
    "reduced"; with a basis too poor for modes 5-8 (4 kept modes, no gyroscopic vectors)
    the check rejects it and the result is the full solve, identical."""
    W = 8000 * RPM
    full = modal(rig, W, n_modes=8)
    red = modal(rig, W, n_modes=8, method="reduced")
    assert red.method == "reduced" and red.error_estimate.shape == (8,)
    assert np.all(_rel_err(red.eigenvalues, full.eigenvalues) < SPEC)
    mac = np.abs(np.sum(np.conj(red.shapes) * full.shapes, 0)) ** 2 / (
        np.sum(np.abs(red.shapes) ** 2, 0) * np.sum(np.abs(full.shapes) ** 2, 0))
    assert np.all(1 - mac < 1e-6)                        # same mode shapes
    poor = ReducedRotor(rig, 8, n_k=4, n_g=0)
    assert poor.modes(W, 8) is None                      # rejected
    lam, _, est, _ = poor.modes(W, 8, tol=np.inf)
    err = _rel_err(lam, full.eigenvalues)
    assert err.max() > SPEC and np.all(est >= err)       # and the bound saw it
    rig.__dict__["_reduced_bases"][(8, (6, 15))] = poor
    try:
        fb = modal(rig, W, n_modes=8, method="reduced")
    finally:
        rig.__dict__["_reduced_bases"].clear()
    assert fb.method == "full"
    assert np.array_equal(fb.eigenvalues, full.eigenvalues)


def test_campbell_reduced_equals_full(rig):
    """Campbell 0-12,000 rpm, 8 branches, on the reduced basis: no fallback, every
    frequency within 0.1 % of the full-model Campbell and every damping ratio within
    the check's bound, the same
    critical speeds to 0.1 % (and self-consistent 1X crossings, f = rpm/60)."""
    red = campbell(rig, SPEEDS, 8)
    full = campbell(rig, SPEEDS, 8, method="full")
    assert red.method == "reduced" and red.fallbacks == 0
    assert np.nanmax(np.abs(red.freq_hz / full.freq_hz - 1)) < SPEC
    # |d zeta| <= |d Re lambda| / |lambda| <= the bound (zeta of modes 7-8 is ~1e-4)
    assert np.nanmax(np.abs(red.zeta - full.zeta)) < DEFAULT_TOL
    assert len(red.critical) == len(full.critical) == 2
    for a, b in zip(red.critical, full.critical):
        assert a["rpm"] == pytest.approx(b["rpm"], rel=SPEC)
        assert a["whirl"] == b["whirl"] and a["mode"] == b["mode"]
        assert a["freq_hz"] == pytest.approx(a["rpm"] / 60, rel=1e-5)


def test_frequency_dependent_bearing_reduced(rig):
    """A bearing stiffening with whirl frequency: each mode iterated to its own whirl
    frequency on the reduced basis gives the full iteration's eigenvalues to 0.1 %."""
    K0, D0 = np.diag([3.8e6, 3.2e6]), np.eye(2) * 250.0
    fd = CallableBearing(6, lambda O, w: (K0 * (1 + 0.5 * abs(w) / (2 * np.pi * 300)), D0),
                         "gas", frequency_dependent=True)
    bl = with_gas_bearing(rig, bearing=fd)
    W = 3000 * RPM
    full = modal(rig, W, bearings=bl, n_modes=4)
    red = modal(rig, W, bearings=bl, n_modes=4, method="reduced")
    assert red.method == "reduced"
    assert np.all(_rel_err(red.eigenvalues, full.eigenvalues) < SPEC)
    # at a 1X crossing the whirl is the spin speed: the critical speeds equal those of
    # the same bearing taken synchronously (full model)
    sync = CallableBearing(6, lambda O, w: fd.func(O, O), "gas")
    c = campbell(rig, SPEEDS, 2, bearings=bl)
    cf = campbell(rig, SPEEDS, 2, bearings=with_gas_bearing(rig, bearing=sync), method="full")
    assert len(c.critical) == len(cf.critical) == 2
    for a, b in zip(c.critical, cf.critical):
        assert a["rpm"] == pytest.approx(b["rpm"], rel=SPEC)


def test_generic_models():
    """Not tied to the rig: a free-free shaft with a disc and no bearings (mass shift
    keeps K_hat definite; the rigid-body roots, below 1 Hz, are counted apart), and a model whose matrices() adds structural damping on all
    DOFs (the basis refuses it: bearing terms outside its DOFs, so the full solve runs)."""
    L, d, E, rho, nu = 0.6, 0.02, 2.1e11, 7800.0, 0.3
    disc, _ = annular_disc(8, 2.0, 0.15, 0.02, rho)
    free = RotorModel(np.full(16, L / 16), d, E, E / (2 * (1 + nu)), rho, nu, discs=[disc])
    W = 6000 * RPM
    full = modal(free, W, n_modes=10, min_freq_hz=1.0)
    red = modal(free, W, n_modes=10, method="reduced", min_freq_hz=1.0)
    assert red.method == "reduced" and full.n_real == red.n_real    # the rigid-body roots
    assert np.all(_rel_err(red.eigenvalues, full.eigenvalues) < SPEC)

    class Damped(RotorModel):
        def matrices(self, Omega=0.0, omega=None, bearings=None):
            M, K, C = super().matrices(Omega, omega, bearings)
            return M, K, C + 1e-5 * K

    dm = Damped(np.full(16, L / 16), d, E, E / (2 * (1 + nu)), rho, nu, discs=[disc],
                bearings=[LinearBearing.isotropic(2, 1e7, 100.0), LinearBearing.isotropic(14, 1e7, 100.0)])
    rr = ReducedRotor(dm, 6)
    with pytest.raises(ReducedBasisError):
        rr.matrices(W)
    assert modal(dm, W, n_modes=6, method="reduced").method == "full"


def test_mass_singular_model_is_refused():
    """A massless shaft (closed-form tests build one) cannot be M-orthonormalised."""
    m = RotorModel([0.1, 0.1], 0.02, 2e11, 8e10, 0.0, 0.3)
    with pytest.raises(ReducedBasisError):
        ReducedRotor(m, 2)


def test_cached_basis_follows_model_changes(rig):
    """The basis kept on the model is rebuilt when its M, K_s or G change in place."""
    m = build_rig()
    a = ReducedRotor.of(m, 8)
    m.K_shaft[0, 0] *= 1.0 + 1e-9
    assert ReducedRotor.of(m, 8) is not a


def test_flexible_bearing_support():
    """With the gas bearing's housing on springs (rotor/bearing_support.py: 2 extra DOFs,
    the film acting between journal and housing) the basis takes the housing DOFs as
    bearing DOFs by itself: 8 modes within 0.1 %, check passed, Campbell without fallback."""
    m = build_rig(overrides={"gas_bearing.support.enabled": True, "gas_bearing.support.kx": 5e6,
                             "gas_bearing.support.ky": 5e6, "gas_bearing.support.cx": 200.0,
                             "gas_bearing.support.cy": 200.0})
    assert m.ndof == 74
    rr = ReducedRotor.of(m, 8)
    assert {72, 73} <= set(rr.dofs)
    for rpm in (0.0, 6000.0, 12000.0):
        full = modal(m, rpm * RPM, n_modes=8)
        red = modal(m, rpm * RPM, n_modes=8, method="reduced")
        assert red.method == "reduced"
        assert np.all(_rel_err(red.eigenvalues, full.eigenvalues) < SPEC)
    assert campbell(m, SPEEDS, 8).fallbacks == 0

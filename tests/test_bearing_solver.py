"""Discrete consistency of the MRE solver: mass conservation, exactness of the
Lund perturbation and of the actuator sensitivity against finite differences,
symmetry reduction, equilibrium, grid convergence."""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.bearing import GasBearing, rpm_to_rad

COARSE = ["grid.n_theta=64", "grid.n_z=16"]


@pytest.fixture(scope="module")
def gb():
    # production physics (4 injectors, Cd(e, u), 7 bar) on a coarser grid: the
    # identities tested here hold on any grid.
    return GasBearing(overrides=COARSE + ["solver.tolerance=1e-13"])


def test_injected_mass_equals_edge_outflow(gb):
    # Finite volumes telescope: the sum of all cell residuals is (injection -
    # edge outflow), so at Newton convergence they agree to the solver tolerance.
    # Required 0.5 %; achieved ~1e-10.
    for e, om in (((0.0, 0.0), 0.0), ((8e-6, -5e-6), rpm_to_rad(10000))):
        s = gb.static(*e, om)
        assert s.injected_total > 0
        assert abs(s.injected_total - s.edge_outflow) < 1e-8 * s.edge_outflow
        assert abs(s.injected_total - s.edge_outflow) < 5e-3 * s.edge_outflow


def test_self_acting_bearing_no_injection():
    g = GasBearing(overrides=COARSE + ["injection.enabled=false"])
    s = g.static(5e-6, 0.0, rpm_to_rad(10000))
    assert s.injected_total == 0 and abs(s.edge_outflow) < 1e-12
    assert s.load_capacity > 0 and 0 < s.attitude_deg < 90   # leads the load in the rotation sense
    s0 = g.static(5e-6, 0.0, 0.0)
    assert s0.load_capacity < 1e-9                           # no speed, no injection: no pressure


@pytest.mark.parametrize("model", ["eu", "constant"])
def test_lund_K_at_zero_whirl_equals_fd_of_static_force(model):
    # K(omega = 0) solves the exact derivative of the discrete residual (incl.
    # the Cd(e) dependence of the eu model), so it equals the derivative of the
    # discrete static force. Central differences with step 1e-3 h0: truncation
    # ~1e-7, Newton noise ~1e-13 / 1e-3 -> tolerance 1e-4 relative (to |K|).
    g = GasBearing(overrides=COARSE + ["solver.tolerance=1e-13", f"discharge.model={model}"])
    e0, om = np.array([6e-6, -4e-6]), rpm_to_rad(8000)
    c = g.coefficients(*e0, om, whirl=0.0)
    d = 1e-3 * g.h0
    Kfd = np.zeros((2, 2))
    for j in range(2):
        de = np.zeros(2)
        de[j] = d
        fp = g.static(*(e0 + de), om, warm=False).force
        fm = g.static(*(e0 - de), om, warm=False).force
        Kfd[:, j] = -(fp - fm) / (2 * d)
    assert np.max(np.abs(c.K - Kfd)) < 1e-4 * np.max(np.abs(Kfd))


def test_actuator_sensitivity_equals_fd(gb):
    e0, om = (3e-6, 1e-6), rpm_to_rad(3000)
    c = gb.coefficients(*e0, om)
    du = 1e-3
    Bfd = np.zeros((2, 2))
    for j in range(2):
        u = np.full(4, gb.bias)
        up, um = u + du * gb.S[:, j], u - du * gb.S[:, j]
        Bfd[:, j] = (gb.static(*e0, om, up).force - gb.static(*e0, om, um).force) / (2 * du)
    assert np.max(np.abs(c.B - Bfd)) < 1e-4 * np.max(np.abs(Bfd))


def test_half_grid_symmetry_matches_full_grid():
    # The mid-plane symmetry reduction must reproduce the full-length solution
    # on the mirrored grid; the clustered face positions come from a numerical
    # inversion (np.interp) that is symmetric only to ~1e-8, hence 1e-6.
    half = GasBearing(overrides=["grid.n_theta=48", "grid.n_z=12", "grid.half=true"])
    full = GasBearing(overrides=["grid.n_theta=48", "grid.n_z=24", "grid.half=false"])
    a = half.coefficients(5e-6, 2e-6, rpm_to_rad(6000))
    b = full.coefficients(5e-6, 2e-6, rpm_to_rad(6000))
    np.testing.assert_allclose(a.static.force, b.static.force, rtol=1e-6)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-6, atol=1e-6 * np.abs(b.K).max())
    np.testing.assert_allclose(a.B, b.B, rtol=1e-6, atol=1e-6 * np.abs(b.B).max())


def test_equilibrium_balances_load(gb):
    q = gb.equilibrium(25.0, 3.0, rpm_to_rad(4000))
    np.testing.assert_allclose(q.static.force + np.array([25.0, 3.0]), 0.0, atol=1e-5)
    assert 0 < q.eX < gb.h0          # the weight pushes the journal down (+X)


def test_grid_convergence():
    # Forces, flow and K on successively doubled grids: the differences shrink
    # (second-order FV, hole integrals exact on every grid). The finest pair
    # differs by < 0.5 %, which justifies the 96 x 24 production grid and the
    # coarser grids of the tests.
    vals = []
    for nt, nz in ((48, 12), (96, 24), (192, 48)):
        g = GasBearing(overrides=[f"grid.n_theta={nt}", f"grid.n_z={nz}"])
        c = g.coefficients(8e-6, -3e-6, rpm_to_rad(10000))
        vals.append(np.array([c.static.force[0], c.static.force[1], c.static.injected_total,
                              c.K[0, 0], c.K[1, 1], c.B[0, 0]]))
    d1 = np.abs(vals[1] - vals[0]) / np.abs(vals[2])
    d2 = np.abs(vals[2] - vals[1]) / np.abs(vals[2])
    assert np.all(d2 < 5e-3), d2
    assert np.max(d2) < np.max(d1)


def test_zero_whirl_damping_is_the_limit_of_the_complex_solve(gb):
    # Two code paths: omega = 0 uses the first-order expansion in i omega on the
    # real factorisation, omega > 0 the complex system. They must meet as omega -> 0
    # (difference O(omega^2 sigma^2) ~ 1e-9 at 0.01 rad/s).
    e0, om = (4e-6, 2e-6), rpm_to_rad(6000)
    c0 = gb.coefficients(*e0, om, whirl=0.0)
    c1 = gb.coefficients(*e0, om, whirl=1e-2)
    np.testing.assert_allclose(c1.K, c0.K, rtol=1e-6, atol=1e-6 * np.abs(c0.K).max())
    np.testing.assert_allclose(c1.D, c0.D, rtol=1e-4, atol=1e-4 * np.abs(c0.D).max())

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


# -- bad input at the API (issue 9) -----------------------------------------------------

def test_non_finite_inputs_name_the_bad_input(gb):
    """Before: NaN or inf speed, eccentricity or voltage gave scipy's "Factor is exactly
    singular". Now a one-line BearingInputError naming the input, at every entry point."""
    import math

    from agb_plant_sim.bearing.model import BearingInputError
    om = rpm_to_rad(3000)
    cases = [(lambda: gb.static(0.0, 0.0, math.nan), "speed omega"),
             (lambda: gb.static(0.0, 0.0, math.inf), "speed omega"),
             (lambda: gb.static(0.0, 0.0, 1e308), "speed omega"),
             (lambda: gb.static(math.nan, 0.0, om), "eX"),
             (lambda: gb.static(0.0, -math.inf, om), "eY"),
             (lambda: gb.static(0.0, 0.0, om, voltages=[math.nan, 5, 5, 5]), "bottom injector"),
             (lambda: gb.static(0.0, 0.0, om, voltages=math.inf), "bottom injector"),
             (lambda: gb.static(0.0, 0.0, om, voltages={"right": 1e308}), "right injector"),
             (lambda: gb.coefficients(0.0, 0.0, math.nan), "speed omega"),
             (lambda: gb.coefficients(0.0, 0.0, om, whirl=math.inf), "whirl"),
             (lambda: gb.coefficients(0.0, 0.0, om, whirl_ratio=math.nan), "whirl_ratio"),
             (lambda: gb.equilibrium(math.nan, 0.0, om), "load"),
             (lambda: gb.equilibrium(1e6, 0.0, om), "load"),
             (lambda: gb.equilibrium(30.0, 0.0, math.nan), "speed omega"),
             (lambda: gb.equilibrium(30.0, 0.0, om, e0=(math.nan, 0.0)), "eX")]
    for call, name in cases:
        with pytest.raises(BearingInputError, match=name) as exc:
            call()
        assert "\n" not in str(exc.value) and "singular" not in str(exc.value)
    # the limits are ranges, not a ban: a voltage past the 10 V closing point is clipped
    e = 0.3 * gb.h0
    np.testing.assert_allclose(gb.static(e, 0.0, om, voltages=12.0).force,
                               gb.static(e, 0.0, om, voltages=10.0).force, rtol=1e-6)


def test_contact_is_checked_analytically_not_on_grid_points(gb):
    """Before: a journal just outside the clearance between two grid points
    (|e| = 1.0001 h0) returned a force silently. The thinnest film is h0 - |e| at the
    angle of e wherever the grid points are: |e| >= h0 is a ContactError (a ValueError,
    as the equilibrium search expects), |e| just below h0 is not."""
    import math

    from agb_plant_sim.bearing.reynolds import ContactError
    sv = gb.solver
    # the angle farthest from every face and cell angle of the grid: there the grid
    # check of the old code saw no contact at |e| = 1.0001 h0
    angles = np.sort(np.concatenate([gb.grid.tc, gb.grid.tf]) % (2 * np.pi))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]]))
    i = int(np.argmax(gaps))
    a = angles[i] + gaps[i] / 2
    e = 1.0001 * gb.h0
    assert np.max(np.cos(angles - a)) * 1.0001 < 1.0          # every grid film > 0
    for call in (lambda: gb.static(e * math.cos(a), e * math.sin(a), rpm_to_rad(3000)),
                 lambda: sv.film(e * math.cos(a), e * math.sin(a)),
                 lambda: gb.static(e * math.cos(math.radians(0.94)), e * math.sin(math.radians(0.94)), 0.0)):
        with pytest.raises(ContactError, match="touches the sleeve"):
            call()
    assert issubclass(ContactError, ValueError)
    Ht, Hz, Hb, Hc = sv.film(0.999 * gb.h0 * math.cos(a), 0.999 * gb.h0 * math.sin(a))
    assert min(Ht.min(), Hc.min()) >= 1 - 0.999 - 1e-12      # >= the analytic minimum film

"""Rotor FE core against closed forms (issue 3): pure numpy/scipy, no rclpy.

Element: Timoshenko (Nelson 1980 / Friswell et al. 2010 §5.4), see
agb_plant_sim/rotor/timoshenko_beam.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.rotor import RotorModel, annular_disc, modal
from agb_plant_sim.rotor.modal import modal_from_matrices, undamped_frequencies
from agb_plant_sim.rotor.timoshenko_beam import cowper_kappa, element_matrices

E, RHO, NU = 2.1e11, 7800.0, 0.3
GS = E / (2 * (1 + NU))
NE = 17


def uniform(L, d, ne=NE, shear=True, rotary=True, rho=RHO):
    return RotorModel(np.full(ne, L / ne), d, E, GS, rho, NU, shear=shear, rotary=rotary)


def pinned(model):
    return [0, 1, 4 * model.ne, 4 * model.ne + 1]


def eb_pinned(L, d, n):
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    k = np.arange(1, n + 1) * np.pi / L
    return k ** 2 * np.sqrt(E * I / (RHO * A)) / (2 * np.pi)


def eb_free(L, d):
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    bl = np.array([4.730040745, 7.853204624, 10.99560784])   # roots of cos(bl) cosh(bl) = 1
    return (bl / L) ** 2 * np.sqrt(E * I / (RHO * A)) / (2 * np.pi)


def timoshenko_pinned(L, d, n):
    """Exact simply-supported Timoshenko beam (modes sin(k z), k = n pi / L): lower
    root of  (rho^2 I / kG) w^4 - (rho A + rho I k^2 (1 + E / kG)) w^2 + E I k^4 = 0
    (Timoshenko 1921; e.g. Han, Benaroya & Wei 1999 eq. for the S-S case)."""
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    kG = cowper_kappa(NU) * GS
    out = []
    for j in range(1, n + 1):
        k = j * np.pi / L
        a = RHO ** 2 * I / kG
        b = -(RHO * A + RHO * I * k ** 2 * (1 + E / kG))
        c = E * I * k ** 4
        w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
        out.append(np.sqrt(w2) / (2 * np.pi))
    return np.array(out)


# --------------------------------------------------------------------- matrices
def test_element_and_global_matrix_properties():
    """M, K symmetric PSD, G skew; a free beam has exactly 4 rigid-body zeros (2 planes x
    translation + tilt)."""
    L = np.array([0.02, 0.05, 0.11])
    Me, Ke, Ge = element_matrices(L, E, GS, RHO, [0.01, 0.03, 0.04], 0.0, NU)
    for Mi, Ki, Gi in zip(Me, Ke, Ge):
        assert np.allclose(Mi, Mi.T, atol=0) and np.allclose(Ki, Ki.T, atol=0)
        assert np.allclose(Gi, -Gi.T, atol=0)
        assert np.linalg.eigvalsh(Mi).min() > 0            # consistent mass: positive definite
        ek = np.linalg.eigvalsh(Ki)
        assert ek.min() > -1e-9 * ek.max()                  # PSD up to round-off
        assert np.sum(ek < 1e-9 * ek.max()) == 4            # 2 rigid modes per plane
    m = uniform(0.5, 0.02)
    disc, _ = annular_disc(1, 1.5, 0.14, 0.03, 7850)
    m2 = RotorModel(m.lengths, m.od, E, GS, RHO, NU, discs=[disc])
    for mm in (m, m2):
        assert np.array_equal(mm.M, mm.M.T) and np.array_equal(mm.K_shaft, mm.K_shaft.T)
        assert np.array_equal(mm.G, -mm.G.T)
        assert np.linalg.eigvalsh(mm.M).min() > 0
        ek = np.linalg.eigvalsh(mm.K_shaft)
        assert ek.min() > -1e-9 * ek.max()
        assert np.sum(ek < 1e-9 * ek.max()) == 4


# --------------------------------------------------------------------- beams
def test_slender_beam_pinned_and_free_vs_euler_bernoulli():
    """L/d = 100: shear and rotary inertia shift the first three frequencies by < 0.1 %,
    17 cubic elements discretise them to < 0.1 % (error ~ (n/ne)^4); the issue's 0.2 %
    therefore checks the element to well inside its expected error and fails on any
    wrong coefficient (a wrong m_i or K term moves frequencies by percents)."""
    L, d = 1.0, 0.01
    m = uniform(L, d)
    f_pp = undamped_frequencies(m, pinned(m))[::2][:3]     # each frequency twice (x, y)
    f_ff = undamped_frequencies(m)[::2][:3]
    ref_pp, ref_ff = eb_pinned(L, d, 3), eb_free(L, d)
    assert np.all(np.abs(f_pp / ref_pp - 1) < 2e-3), f_pp / ref_pp - 1
    assert np.all(np.abs(f_ff / ref_ff - 1) < 2e-3), f_ff / ref_ff - 1
    # pure Euler-Bernoulli element (no shear, no rotary inertia): consistent mass is an
    # upper bound (Rayleigh-Ritz), discretisation error only: 0 < err < 0.05 %.
    e = uniform(L, d, shear=False, rotary=False)
    err = np.concatenate([undamped_frequencies(e, pinned(e))[::2][:3] / ref_pp - 1,
                          undamped_frequencies(e)[::2][:3] / ref_ff - 1])
    assert np.all(err > -1e-9) and np.all(err < 5e-4), err


def test_thick_timoshenko_beam_pinned_vs_closed_form():
    """L/d = 5: Euler-Bernoulli over-predicts modes 1-3 by 4.7/17/34 % and a shear-free
    (Rayleigh) element by 3.4/12/21 %. The Timoshenko element matches the exact
    Timoshenko S-S frequencies within 0.2 % on modes 1-2 and 0.5 % on mode 3 with 17
    elements (achieved 0.01/0.12/0.44 %: discretisation, which halving the elements
    must shrink at least 3x, i.e. the error is mesh error, not a formulation error)."""
    L, d = 0.25, 0.05
    ref = timoshenko_pinned(L, d, 3)
    eb = eb_pinned(L, d, 3)
    assert np.all(eb / ref - 1 > 0.04)                   # shear + rotary inertia visibly matter
    m = uniform(L, d)
    err = undamped_frequencies(m, pinned(m))[::2][:3] / ref - 1
    assert np.all(np.abs(err) < [2e-3, 2e-3, 5e-3]), err
    fine = uniform(L, d, ne=2 * NE)
    err2 = undamped_frequencies(fine, pinned(fine))[::2][:3] / ref - 1
    assert np.all(np.abs(err2) < np.abs(err) / 3), (err, err2)
    r = uniform(L, d, shear=False)
    fr = undamped_frequencies(r, pinned(r))[::2][:3]
    assert np.all(fr / ref - 1 > 0.03)                   # no shear: cannot reach it


# --------------------------------------------------------------------- gyroscopics
def _cantilever_disc(Omega):
    """Disc (node 0) on a massless 17-element Timoshenko cantilever clamped at node 17.
    Massless interior DOFs are condensed statically (exact for a massless shaft)."""
    L, d = 0.3, 0.02
    m_d, od = 2.0, 0.2
    disc, _ = annular_disc(0, m_d, od, 0.02, 7850)
    model = RotorModel(np.full(NE, L / NE), d, E, GS, 0.0, NU, discs=[disc])
    free = np.arange(4 * NE)                           # all but the clamped node 17
    dd = np.arange(4)
    ii = np.arange(4, 4 * NE)
    K = model.K_shaft[np.ix_(free, free)]
    Kr = K[np.ix_(dd, dd)] - K[np.ix_(dd, ii)] @ np.linalg.solve(K[np.ix_(ii, ii)], K[np.ix_(ii, dd)])
    res = modal_from_matrices(model.M[:4, :4], Kr, Omega * model.G[:4, :4], Omega, n_modes=4)
    # closed form: cantilever tip flexibility with shear, plane (w, psi)
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    kGA = cowper_kappa(NU) * GS * A
    Fl = np.array([[L ** 3 / (3 * E * I) + L / kGA, L ** 2 / (2 * E * I)],
                   [L ** 2 / (2 * E * I), L / (E * I)]])
    k = np.linalg.inv(Fl)
    k11, k12, k22 = k[0, 0], k[0, 1], k[1, 1]
    # forward whirl at w > 0: (k11 - m w^2)(k22 - Id w^2 + Ip Omega w) - k12^2 = 0;
    # its negative roots are the backward whirls.
    Id, Ip = disc.Id, disc.Ip
    poly = [m_d * Id, -m_d * Ip * Omega, -(k11 * Id + m_d * k22), k11 * Ip * Omega,
            k11 * k22 - k12 ** 2]
    roots = np.roots(poly).real / (2 * np.pi)
    return res, np.sort(roots[roots > 0]), np.sort(-roots[roots < 0])


@pytest.mark.parametrize("rpm", [0.0, 10000.0, 30000.0])
def test_disc_on_massless_shaft_gyroscopic_split(rpm):
    """Forward/backward frequencies of a disc on a massless cantilever vs the closed-form
    quartic, within the issue's 0.5 % (the condensation is exact, so the achieved error
    is round-off; the tolerance catches a wrong sign or factor of G, which moves the
    split by its full size, > 5 % here at 30 krpm)."""
    res, fwd, bwd = _cantilever_disc(rpm * np.pi / 30)
    f = res.freq_hz
    if rpm == 0:
        ref = np.sort(np.concatenate([fwd, bwd]))
        assert np.allclose(f, ref, rtol=5e-3)
        return
    F = np.sort(f[np.array(res.direction) == "F"])
    B = np.sort(f[np.array(res.direction) == "B"])
    assert len(F) == 2 and len(B) == 2
    assert np.allclose(F, fwd, rtol=5e-3), (F, fwd)
    assert np.allclose(B, bwd, rtol=5e-3), (B, bwd)
    if rpm == 30000:
        assert (F[1] - B[1]) / B[1] > 0.05        # the split is large enough to be tested


def test_forward_rises_backward_falls_with_speed():
    """Disc on an overhung shaft with isotropic bearings: each pair splits, forward up,
    backward down, monotonically over 0..30 krpm (gyroscopic stiffening / softening)."""
    from agb_plant_sim.rotor import LinearBearing
    L = np.full(NE, 0.5 / NE)
    disc, _ = annular_disc(0, 1.5, 0.14, 0.03, 7850)
    b = [LinearBearing.isotropic(6, 3e6, 100.0), LinearBearing.isotropic(15, 1e9)]
    m = RotorModel(L, 0.025, E, GS, RHO, NU, discs=[disc], bearings=b)
    prev = None
    for rpm in (3000, 10000, 20000, 30000):
        r = modal(m, rpm * np.pi / 30, n_modes=4)
        assert r.direction[:4] == ["B", "F", "B", "F"], r.direction
        if prev is not None:
            assert np.all(r.freq_hz[[1, 3]] > prev.freq_hz[[1, 3]])    # forward rises
            assert np.all(r.freq_hz[[0, 2]] < prev.freq_hz[[0, 2]])    # backward falls
        prev = r


def test_whirl_classification_of_circular_orbits():
    from agb_plant_sim.rotor.modal import whirl_ratio
    q = np.zeros((8, 2), complex)
    q[0, 0], q[1, 0] = 1, -1j          # x = cos wt, y = sin wt: X -> Y, forward
    q[0, 1], q[1, 1] = 1, 1j           # backward
    assert np.allclose(whirl_ratio(q), [1, -1])


def test_shaft_inertia_and_gyroscopic_matrix_of_rigid_motions():
    """Sign and size of the shaft's distributed G: for rigid tilts about the mid-point
    (theta_x: y = -(z - zc) theta_x; theta_y: x = +(z - zc) theta_y, as dy/dz = -theta_x,
    dx/dz = +theta_y) the assembled matrices must give exactly the rigid-body inertias of
    a stepped shaft: u_ax' G u_ay = +Ip (same sign as a disc), u' M u = Id about zc,
    translation mass = m. Exact (the shape functions reproduce rigid motions)."""
    L = np.array([0.01, 0.03, 0.02, 0.05, 0.04])
    od = np.array([0.03, 0.04, 0.022, 0.03, 0.01])
    m = RotorModel(L, od, E, GS, RHO, NU)
    z = m.z
    A, I = np.pi * od ** 2 / 4, np.pi * od ** 4 / 64
    mass = np.sum(RHO * A * L)
    zc = np.sum(RHO * A * L * 0.5 * (z[:-1] + z[1:])) / mass
    ua = np.zeros(m.ndof); ua[1::4] = -(z - zc); ua[2::4] = 1.0
    ub = np.zeros(m.ndof); ub[0::4] = z - zc; ub[3::4] = 1.0
    ut = np.zeros(m.ndof); ut[0::4] = 1.0
    Ip = np.sum(RHO * 2 * I * L)
    a0, a1 = z[:-1] - zc, z[1:] - zc
    Id = np.sum(RHO * A * (a1 ** 3 - a0 ** 3) / 3 + RHO * I * L)
    assert ua @ m.G @ ub == pytest.approx(Ip, rel=1e-10)
    assert ub @ m.G @ ua == pytest.approx(-Ip, rel=1e-10)
    assert ua @ m.M @ ua == pytest.approx(Id, rel=1e-10)
    assert ub @ m.M @ ub == pytest.approx(Id, rel=1e-10)
    assert ut @ m.M @ ut == pytest.approx(mass, rel=1e-12)
    assert np.allclose(m.K_shaft @ ua, 0, atol=1e-6) and np.allclose(m.K_shaft @ ub, 0, atol=1e-6)

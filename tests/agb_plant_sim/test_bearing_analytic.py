"""Verification of the MRE discretisation against analytic limits of the
compressible Reynolds equation (plain self-acting journal, no injection).

References
* Ausman, J.S. (1961) "An improved analytical solution for self-acting,
  gas-lubricated journal bearings of finite length", J. Basic Eng. 83: 188-194:
  first-order (small eccentricity) solution P = 1 + eps Re[f(zeta) e^{i theta}],
  f'' - (1 + i Lambda) f = i Lambda, f = 0 at the edges.
* Lund, J.W. (1968) "Calculation of stiffness and damping properties of gas
  bearings", J. Lubr. Technol. 90: 793-803; the concentric (zeroth order p0 = Pa)
  perturbation gives closed forms for K + i omega D for any whirl frequency,
  derived below with the squeeze number sigma.
* Sommerfeld (long bearing) and Ocvirk (short bearing) incompressible limits,
  e.g. Hamrock, Schmid & Jacobson, Fundamentals of Fluid Film Lubrication, 2nd
  ed., ch. 10/11 (full 2-pi film: a gas bearing does not cavitate).
* Gross, W.A. (1962) Gas Film Lubrication, Wiley: large bearing number limit,
  p h -> const in the film away from the edges.
Derivations of the closed forms are in the docstrings of the helpers.
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_plant_sim.bearing import GasBearing


def self_acting(L=0.04, nt=96, nz=24, *extra):
    return GasBearing(overrides=["injection.enabled=false", f"bearing.length={L}",
                                 f"grid.n_theta={nt}", f"grid.n_z={nz}", "grid.cluster_amp=0.0", *extra])


def omega_for(gb, lam):
    return lam * gb.pa * gb.h0 ** 2 / (6 * gb.mu * gb.R ** 2)


def ausman_force(gb, lam, eps):
    """First-order force for H = 1 + eps cos(theta) (journal displaced to -X):
    int f dzeta = -i L/(1 + i L) [Lt - (2/k) tanh(k Lt / 2)], k^2 = 1 + i Lambda;
    FX = -Pa R^2 eps pi Re(I), FY = +Pa R^2 eps pi Im(I)."""
    Lt = gb.L / gb.R
    k = np.sqrt(1 + 1j * lam)
    I = -1j * lam / (1 + 1j * lam) * (Lt - 2 / k * np.tanh(k * Lt / 2))
    return -gb.pa * gb.R ** 2 * eps * np.pi * np.array([I.real, -I.imag])


def concentric_impedance(gb, lam, sigma):
    """Z_XX, Z_YX for the concentric bearing. With h = -cos(theta) per h0 of
    displacement, p = (a e^{i theta} + b e^{-i theta})/2 solves
    a'' - (1 + i G) a = -i G, G = Lambda + sigma (b: G = sigma - Lambda), so
    int a = (i G / k^2)(Lt - (2/k) tanh(k Lt/2)), k^2 = 1 + i G, and
    Z_XX = Pa R^2 pi/(2 h0) (Ia + Ib), Z_YX = i Pa R^2 pi/(2 h0) (Ia - Ib)."""
    Lt = gb.L / gb.R

    def I(G):
        k = np.sqrt(1 + 1j * G)
        return (1j * G / k ** 2) * (Lt - 2 / k * np.tanh(k * Lt / 2))
    Ia, Ib = I(lam + sigma), I(sigma - lam)
    c = gb.pa * gb.R ** 2 * np.pi / (2 * gb.h0)
    return c * (Ia + Ib), 1j * c * (Ia - Ib)


@pytest.fixture(scope="module")
def gb_ld1():
    return self_acting()


@pytest.mark.parametrize("lam", [0.5, 1.0, 5.0, 10.0])
def test_ausman_small_eccentricity(gb_ld1, lam):
    # eps = 0.01: nonlinear O(eps) terms ~1e-2 relative would cancel in FX/FY to
    # O(eps^2) by symmetry; measured agreement on 96x24 (half) is 0.05-0.25 %,
    # the spatial discretisation error, growing with Lambda (steeper Couette
    # layers). Tolerance 0.5 %.
    eps = 0.01
    s = gb_ld1.static(-eps * gb_ld1.h0, 0.0, omega_for(gb_ld1, lam))
    ref = ausman_force(gb_ld1, lam, eps)
    np.testing.assert_allclose(s.force, ref, rtol=5e-3)


@pytest.mark.parametrize("lam,wr", [(0.5, 0.0), (0.5, 1.0), (2.0, 0.5), (2.0, 2.0), (10.0, 1.0)])
def test_concentric_dynamic_coefficients(gb_ld1, lam, wr):
    # Lund perturbation about p0 = Pa against the closed form. Errors measured
    # 0.01-0.7 % (discretisation); entries that pass near zero (K_YX at
    # Lambda = 2, synchronous) are compared against the matrix norm instead.
    om = omega_for(gb_ld1, lam)
    c = gb_ld1.coefficients(0.0, 0.0, om, whirl_ratio=wr)
    w = wr * om
    sig = 12 * gb_ld1.mu * w * gb_ld1.R ** 2 / (gb_ld1.pa * gb_ld1.h0 ** 2)
    Zxx, Zyx = concentric_impedance(gb_ld1, lam, sig)
    if w == 0:
        d = 1e-7
        Zxp, Zyp = concentric_impedance(gb_ld1, lam, d)
        dw = d * gb_ld1.pa * gb_ld1.h0 ** 2 / (12 * gb_ld1.mu * gb_ld1.R ** 2)
        Dxx, Dyx = (Zxp - Zxx).imag / dw, (Zyp - Zyx).imag / dw
    else:
        Dxx, Dyx = Zxx.imag / w, Zyx.imag / w
    Kn = abs(Zxx.real) + abs(Zyx.real)
    Dn = abs(Dxx) + abs(Dyx)
    assert abs(c.K[0, 0] - Zxx.real) < 1e-2 * Kn
    assert abs(c.K[1, 0] - Zyx.real) < 1e-2 * Kn
    assert abs(c.D[0, 0] - Dxx) < 1e-2 * Dn
    assert abs(c.D[1, 0] - Dyx) < 1e-2 * Dn
    # isotropy of the concentric bearing: K_YY = K_XX, K_XY = -K_YX
    np.testing.assert_allclose([c.K[1, 1], -c.K[0, 1]], [c.K[0, 0], c.K[1, 0]], rtol=1e-6, atol=1e-6 * Kn)


def test_sommerfeld_long_bearing_incompressible_limit():
    # L/D = 10, Lambda = 1e-3: p - Pa = Pa Lambda p~ + O(Lambda^2) (compressibility
    # relative O(Lambda) = 0.1 %); at mid-length the end effect ~exp(-L/(2R)) is
    # negligible. Full Sommerfeld pressure p = 6 mu U R eps sin(2 + eps cos) /
    # (c^2 (2 + eps^2)(1 + eps cos)^2). Measured max error 0.15 / 0.3 / 1.0 % of
    # the peak for eps = 0.2 / 0.5 / 0.8 (128 cells around). Tolerances 2x.
    gb = self_acting(0.4, 128, 40)
    om = omega_for(gb, 1e-3)
    for eps, tol in ((0.2, 3e-3), (0.5, 6e-3), (0.8, 2e-2)):
        s = gb.static(-eps * gb.h0, 0.0, om)
        P = s.pressure
        m = P.shape[0] // 2
        pm = 0.5 * (P[m - 1] + P[m]) - gb.pa
        th = s.theta
        ref = (6 * gb.mu * om * gb.R * gb.R / gb.h0 ** 2 * eps * np.sin(th) * (2 + eps * np.cos(th))
               / ((2 + eps ** 2) * (1 + eps * np.cos(th)) ** 2))
        assert np.max(np.abs(pm - ref)) < tol * np.max(np.abs(ref))


def test_ocvirk_short_bearing_incompressible_limit():
    # L/D = 0.1: the short-bearing theory neglects the circumferential Poiseuille
    # flow, an O((L/D)^2 / (1 - eps^2)) relative error; measured 0.4 / 0.8 / 2.8 %
    # at eps = 0.2 / 0.5 / 0.8. Full-film load (perpendicular to the line of
    # centres, radial part zero): W = pi mu U L^3 eps / (2 c^2 (1 - eps^2)^1.5).
    gb = self_acting(0.004, 128, 24)
    om = omega_for(gb, 1e-3)
    U = om * gb.R
    for eps, tol in ((0.2, 1e-2), (0.5, 1.5e-2), (0.8, 4e-2)):
        s = gb.static(-eps * gb.h0, 0.0, om)
        W = np.pi * gb.mu * U * gb.L ** 3 * eps / (2 * gb.h0 ** 2 * (1 - eps ** 2) ** 1.5)
        assert abs(abs(s.force[1]) / W - 1) < tol
        assert abs(s.force[0]) < 1e-3 * W


def test_large_bearing_number_limit_ph_constant():
    # Gross (1962): as Lambda -> infinity the Couette term dominates and p h
    # tends to a constant around the circumference away from the edges, while the
    # load saturates (compressibility limit). Measure the circumferential
    # variation of P H relative to that of P at mid-length: it must fall roughly
    # like 1/Lambda, and the load must level off.
    gb = self_acting(0.04, 320, 12)
    eps = 0.5
    ratios, loads = [], []
    for lam in (10.0, 40.0, 160.0):
        s = gb.static(-eps * gb.h0, 0.0, omega_for(gb, lam))
        P = s.pressure[s.pressure.shape[0] // 2] / gb.pa
        H = 1 + eps * np.cos(s.theta)
        ratios.append(np.ptp(P * H) / np.ptp(P))
        loads.append(s.load_capacity)
    assert ratios[1] < 0.5 * ratios[0] and ratios[2] < 0.5 * ratios[1]
    assert ratios[2] < 0.1
    g1, g2 = loads[1] / loads[0], loads[2] / loads[1]
    assert g2 - 1 < 0.5 * (g1 - 1)          # load growth slows down
    assert g2 < 1.1

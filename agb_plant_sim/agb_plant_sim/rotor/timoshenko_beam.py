"""Rotating Timoshenko shaft element: consistent mass, stiffness and gyroscopic matrices.

Formulation
-----------
Two-node element, 4 DOF per node, element DOF order (same as the global order,
see :mod:`.assembly`)::

    [x1, y1, ax1, ay1, x2, y2, ax2, ay2]

* ``x`` vertical translation (X, gravity along -X here, see ``rig.py``), ``y``
  horizontal translation, ``ax`` = theta_x the small rotation about +X, ``ay`` =
  theta_y the small rotation about +Y; Z is the spin axis, the rotor spins at
  ``Omega > 0`` about +Z. With right-handed small rotations the bending slopes
  are ``dx/dz ~ +theta_y`` and ``dy/dz ~ -theta_x`` (Euler-Bernoulli limit).

The plane matrices are the classical Timoshenko beam with shear parameter
``phi = 12 E I / (kappa G A L^2)``: the cubic shape functions that satisfy the
homogeneous static Timoshenko equations exactly (Przemieniecki 1968; Nelson
1980, "A finite rotating shaft element using Timoshenko beam theory", J. Mech.
Design 102, 793-803; written out in Friswell, Penny, Garvey & Lees, *Dynamics
of Rotating Machines*, CUP 2010, §5.4.3, eqs. 5.95-5.103):

* ``K = E I / ((1+phi) L^3) [[12, 6L, -12, 6L], [6L, (4+phi)L^2, -6L, (2-phi)L^2], ...]``
* translational mass ``M_T`` (coefficients m1..m6 below) and rotary-inertia
  mass ``M_R`` (r1..r4), both consistent;
* gyroscopic matrix: the spinning section carries polar inertia
  ``rho J = 2 rho I`` per unit length, so ``G`` is twice the rotary-inertia
  matrix, coupling the two planes with opposite signs (skew-symmetric).

Plane XZ uses ``[x1, ay1, x2, ay2]`` directly (``ay = dx/dz``); plane YZ uses
``[y1, -ax1, y2, -ax2]`` (``-ax = dy/dz``), i.e. ``T M T`` with
``T = diag(1, -1, 1, -1)``.

Sign convention of the equation of motion (note: opposite sign of G to the
thesis' ``M q'' - Omega G q' + K q``)::

    M q'' + (D + Omega G) q' + K q = f

so that for a spinning disc ``Id ax'' + Ip Omega ay' = M_x`` and
``Id ay'' - Ip Omega ax' = M_y`` (the angular-momentum balance
``dH/dt = w x H`` with ``H = Ip Omega e_z``): forward whirl stiffens with speed.

Everything is vectorised over elements: inputs are arrays of length ``ne``,
outputs ``(ne, 8, 8)``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["cowper_kappa", "section_properties", "plane_matrices", "element_matrices",
           "XZ_DOFS", "YZ_DOFS"]

#: element-local indices of the XZ plane DOFs [x1, ay1, x2, ay2]
XZ_DOFS = np.array([0, 3, 4, 7])
#: element-local indices of the YZ plane DOFs [y1, ax1, y2, ax2] (used as [y, -ax])
YZ_DOFS = np.array([1, 2, 5, 6])
_T = np.array([1.0, -1.0, 1.0, -1.0])


def cowper_kappa(nu, inner_ratio=0.0):
    """Shear coefficient of a (hollow) circular section, Cowper (1966), J. Appl.
    Mech. 33, 335-340 (the form quoted by Friswell et al. 2010, eq. 5.96):
    ``kappa = 6(1+nu)(1+m^2)^2 / ((7+6nu)(1+m^2)^2 + (20+12nu) m^2)``, m = ri/ro.
    Solid section: ``6(1+nu)/(7+6nu)`` (0.886 for nu = 0.3)."""
    nu = np.asarray(nu, float)
    m2 = np.asarray(inner_ratio, float) ** 2
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def section_properties(od, idia=0.0):
    """Area and diametral second moment of area of a circular (hollow) section."""
    od = np.asarray(od, float)
    idia = np.asarray(idia, float)
    A = np.pi / 4 * (od ** 2 - idia ** 2)
    I = np.pi / 64 * (od ** 4 - idia ** 4)
    return A, I


def plane_matrices(L, EI, kGA, rhoA, rhoI):
    """4x4 plane matrices of the Timoshenko element, DOFs ``[w1, s1, w2, s2]``
    (s = dw/dz in the EB limit). Returns ``(K, M_T, M_R)`` each ``(ne, 4, 4)``.

    ``kGA = inf`` gives the Euler-Bernoulli (Rayleigh, with rotary inertia) element.
    """
    L = np.atleast_1d(np.asarray(L, float))
    EI = np.broadcast_to(np.asarray(EI, float), L.shape)
    kGA = np.broadcast_to(np.asarray(kGA, float), L.shape)
    rhoA = np.broadcast_to(np.asarray(rhoA, float), L.shape)
    rhoI = np.broadcast_to(np.asarray(rhoI, float), L.shape)
    with np.errstate(divide="ignore"):
        phi = np.where(np.isinf(kGA), 0.0, 12.0 * EI / (kGA * L ** 2))
    ne = L.size
    L2 = L * L

    # stiffness
    c = EI / ((1 + phi) * L ** 3)
    K = np.empty((ne, 4, 4))
    K[:, 0, 0] = 12; K[:, 0, 1] = 6 * L; K[:, 0, 2] = -12; K[:, 0, 3] = 6 * L
    K[:, 1, 1] = (4 + phi) * L2; K[:, 1, 2] = -6 * L; K[:, 1, 3] = (2 - phi) * L2
    K[:, 2, 2] = 12; K[:, 2, 3] = -6 * L
    K[:, 3, 3] = (4 + phi) * L2
    K = _symmetrise_upper(K) * c[:, None, None]

    # translational (consistent) mass
    p, p2 = phi, phi * phi
    m1 = 13 / 35 + 7 * p / 10 + p2 / 3
    m2 = (11 / 210 + 11 * p / 120 + p2 / 24) * L
    m3 = 9 / 70 + 3 * p / 10 + p2 / 6
    m4 = -(13 / 420 + 3 * p / 40 + p2 / 24) * L
    m5 = (1 / 105 + p / 60 + p2 / 120) * L2
    m6 = -(1 / 140 + p / 60 + p2 / 120) * L2
    MT = np.empty((ne, 4, 4))
    MT[:, 0, 0] = m1; MT[:, 0, 1] = m2; MT[:, 0, 2] = m3; MT[:, 0, 3] = m4
    MT[:, 1, 1] = m5; MT[:, 1, 2] = -m4; MT[:, 1, 3] = m6
    MT[:, 2, 2] = m1; MT[:, 2, 3] = -m2
    MT[:, 3, 3] = m5
    MT = _symmetrise_upper(MT) * (rhoA * L / (1 + phi) ** 2)[:, None, None]

    # rotary inertia (consistent)
    r1 = np.full(ne, 6 / 5)
    r2 = (1 / 10 - p / 2) * L
    r3 = (2 / 15 + p / 6 + p2 / 3) * L2
    r4 = (-1 / 30 - p / 6 + p2 / 6) * L2
    MR = np.empty((ne, 4, 4))
    MR[:, 0, 0] = r1; MR[:, 0, 1] = r2; MR[:, 0, 2] = -r1; MR[:, 0, 3] = r2
    MR[:, 1, 1] = r3; MR[:, 1, 2] = -r2; MR[:, 1, 3] = r4
    MR[:, 2, 2] = r1; MR[:, 2, 3] = -r2
    MR[:, 3, 3] = r3
    MR = _symmetrise_upper(MR) * (rhoI / (L * (1 + phi) ** 2))[:, None, None]
    return K, MT, MR


def _symmetrise_upper(A):
    iu = np.triu_indices(4, 1)
    A[:, iu[1], iu[0]] = A[:, iu[0], iu[1]]
    return A


def element_matrices(L, E, G_shear, rho, od, idia=0.0, nu=0.3, *, od_stiff=None,
                     shear=True, rotary=True):
    """Element ``(M, K, G)``, each ``(ne, 8, 8)`` in the order
    ``[x1, y1, ax1, ay1, x2, y2, ax2, ay2]``.

    ``od``/``idia`` set mass and inertia; ``od_stiff`` (default ``od``) sets the
    bending and shear stiffness (a shrink-fitted sleeve may add mass without its
    full stiffness). ``shear=False`` gives the Rayleigh beam, ``rotary=False``
    drops rotary inertia and gyroscopics (Euler-Bernoulli beam).
    ``G`` multiplies ``Omega`` and is skew: ``M q'' + Omega G q' + K q = f``.
    """
    L = np.atleast_1d(np.asarray(L, float))
    bc = lambda v: np.broadcast_to(np.asarray(v, float), L.shape)  # noqa: E731
    E, G_shear, rho, od, idia, nu = map(bc, (E, G_shear, rho, od, idia, nu))
    od_k = od if od_stiff is None else bc(od_stiff)
    A, I = section_properties(od, idia)
    Ak, Ik = section_properties(od_k, idia)
    kappa = cowper_kappa(nu, np.where(od_k > 0, idia / od_k, 0.0))
    kGA = kappa * G_shear * Ak if shear else np.full(L.shape, np.inf)
    Kp, MT, MR = plane_matrices(L, E * Ik, kGA, rho * A, rho * I if rotary else 0.0)
    Mp = MT + MR
    ne = L.size
    M = np.zeros((ne, 8, 8)); K = np.zeros((ne, 8, 8)); G = np.zeros((ne, 8, 8))
    T = _T
    xz = np.ix_(XZ_DOFS, XZ_DOFS)
    yz = np.ix_(YZ_DOFS, YZ_DOFS)
    M[:, xz[0], xz[1]] = Mp
    K[:, xz[0], xz[1]] = Kp
    M[:, yz[0], yz[1]] = T[:, None] * Mp * T[None, :]
    K[:, yz[0], yz[1]] = T[:, None] * Kp * T[None, :]
    if rotary:
        # polar inertia rho*J = 2 rho I per unit length; for a hollow section J = 2 I too.
        MRg = 2.0 * MR
        # YZ rows (theta_x eq.) <- XZ rates: -2 T MR ; XZ rows (theta_y eq.) <- YZ rates: +2 MR T
        G[:, YZ_DOFS[:, None], XZ_DOFS[None, :]] = -(T[:, None] * MRg)
        G[:, XZ_DOFS[:, None], YZ_DOFS[None, :]] = MRg * T[None, :]
    return M, K, G

"""Lund's first-order perturbation of the MRE: K + i omega D and B* = dF/du.

Lund (1968), "Calculation of stiffness and damping properties of gas
bearings", J. Lubr. Technol. 90(4): 793-803; thesis eq. 3.9. The journal
performs a small harmonic motion de e^{i omega t} about the static position;
with p = p0 + dp e^{i omega t} the residual of the discrete MRE (reynolds.py)
is linearised, giving for each direction X, Y one complex *linear* problem on
the same grid and with the same matrix as the steady Newton step plus the
squeeze term:

    (J + i sigma_c A H0) dP = -(dR/de + i sigma_c A P0 dH/de) de

with J the steady Jacobian, sigma_c = 12 mu omega R^2 / (Pa h0^2) the squeeze
number and A the cell areas. dR/de holds every dependence of the discrete
residual on the displacement: film thickness in the Poiseuille and Couette
fluxes and, for the Cd(e, u) model, the discharge coefficient. Integrating
dP gives -dF = (K + i omega D) de. Because J is the exact derivative of the
discrete residual, K at omega = 0 is the exact derivative of the discrete
static force (tested against finite differences to 1e-4). At omega = 0 the
damping is the first-order term of the expansion in i omega (one more real
solve with the stored factorisation).

Actuator sensitivity: the source coefficient g_i of injector i depends on its
voltage through Cd; dF/du_i = (dF/dg_i)(dg_i/du_i) from one more linear solve
per injector with the stored steady factorisation (quasi-static, as measured
in J3: the slope of the static force against voltage).
"""
from __future__ import annotations

import numpy as np

__all__ = ["impedance", "actuator_sensitivity"]


def impedance(solver, state, omega_whirl: float, dg_de=None):
    """(K, D), each 2x2 (N/m, N s/m), at whirl frequency ``omega_whirl`` (rad/s)."""
    sigma_per_omega = 12.0 * solver.mu * solver.R ** 2 / (solver.pa * solver.h0 ** 2)
    return solver.impedance(state, sigma_per_omega, float(omega_whirl), dg_de)


def actuator_sensitivity(solver, state, dg_du):
    """dF/du_i (2 x n_orifices, N/V) given dg_i/du_i (per volt)."""
    return solver.source_sensitivity(state) * np.asarray(dg_du)[None, :]

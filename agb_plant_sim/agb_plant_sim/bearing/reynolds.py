"""Compressible isothermal Reynolds equation with orifice injection (MRE):
conservative finite volumes, Newton with an analytic sparse Jacobian, and the
first-order (Lund) perturbation equations on the same operator.

Scaled variables: P = p / Pa, H = h / h0, zeta = z / R, bearing number
Lambda = 6 mu Omega R^2 / (Pa h0^2), squeeze number sigma = 12 mu omega R^2 /
(Pa h0^2). The scaled mass flux (per unit width, times 12 mu R T R / (Pa^2 h0^3)) is

    f_theta = -P H^3 dP/dtheta + Lambda P H,     f_zeta = -P H^3 dP/dzeta

and the MRE is  div f + sigma d(PH)/dtau = Gamma P (Ps - P)  inside the holes,
Gamma = 3 R^2 Cd F(r) / (h0^3 l0) (see injection.py).

Discretisation. Cell-centred finite volumes on the (theta, zeta) grid of
grid.py; the residual of a cell is its net scaled mass outflow minus its
injected mass, so the discrete mass balance telescopes exactly: at convergence
the injected mass flow equals the edge outflow to round-off. Diffusive face
flux with the arithmetic face pressure, which is the exact identity
P dP = d(P^2)/2 on a two-point stencil:
    -H_f^3 (P_b^2 - P_a^2) / (2 d_ab),
H_f the exact film thickness at the face; Couette flux Lambda H_f (P_a+P_b)/2
(central, second order; the cell Peclet number Lambda d / (P H^2) stays < 2 on
the production grids). Ambient pressure at the edge(s) imposed at the face
(half-cell distance); symmetry (zero flux) at the mid-plane on half grids.

Jacobian. Exact derivative of the discrete residual, assembled into a fixed
CSC sparsity pattern computed once (5-point stencil + periodic wrap; the
scatter map from stencil contributions to CSC slots is precomputed, so each
Newton step only refills the data array with one bincount) and factorised by
SuperLU with the COLAMD column ordering (robust at any bearing number, see
``FilmSolver.__init__``). The factorisation at the
converged state is kept and reused for every perturbation right-hand side
(K at zero whirl, D at zero whirl, B*); a non-zero whirl frequency needs one
complex factorisation for both directions.

Globalisation. Newton starts from the solution of a linear Psi = P^2 problem
(see ``initial_guess``) or a warm start, with a backtracking line search on
the max-norm of the residual and a positivity guard on P.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["FilmSolver", "FilmState", "ConvergenceError", "ContactError"]


class ConvergenceError(RuntimeError):
    """Newton did not converge."""


class ContactError(ValueError):
    """The journal touches or passes the sleeve: |e| >= h0 (no film)."""


@dataclass
class FilmState:
    """A converged steady film. Pressures scaled by Pa (``P``, shape (nz, nt)).
    Forces in N on the journal (X down, Y at theta = 90 deg), flows in kg/s."""
    P: np.ndarray
    force: np.ndarray
    inj_flow: np.ndarray
    edge_flow: float
    iterations: int
    residual: float
    lu: Any = field(repr=False, default=None)      # scipy SuperLU factor of the Jacobian (None: not solved)
    jac: Any = field(repr=False, default=None)     # the sparse Jacobian
    ex: float = 0.0
    ey: float = 0.0
    lam: float = 0.0
    g: np.ndarray | None = field(repr=False, default=None)
    ps: np.ndarray | None = field(repr=False, default=None)


class FilmSolver:
    """Steady MRE solver + linear perturbation operators on a fixed grid.

    Parameters: ``grid`` (grid.Grid), radius ``R``, clearance ``h0``, viscosity
    ``mu``, ambient pressure ``pa``, gas constant times temperature ``rt``
    (J/kg), feeding length ``l0``, hole weights ``W`` (n_orifices x n_cells, m^4
    from injection.cell_weights)."""

    def __init__(self, grid, R, h0, mu, pa, rt, l0, W):
        self.grid, self.R, self.h0, self.mu, self.pa, self.rt, self.l0 = grid, R, h0, mu, pa, rt, l0
        self.W = np.atleast_2d(np.asarray(W, float))
        # SuperLU column ordering: COLAMD. Its fill bound holds for any row interchange
        # of partial pivoting, which the Couette terms force at large bearing numbers
        # (they cancel on the diagonal, so off-diagonals dominate): measured fill
        # nnz(L+U) is flat over Lambda 0.1-1000 (96x24: 107-113k; 192x48: 634-639k).
        # Minimum degree on A^T + A has 30-40 % less fill while the diagonal pivots
        # hold (Lambda <= 100) but blows up past them: 96x24 at Lambda = 1000 1.59M
        # fill, 344 ms per factorisation vs 4.3 ms; 192x48 > 60 s per solve vs 0.4 s.
        # Results agree to the Newton tolerance (bench/bearing_ordering.py).
        self.permc = "COLAMD"
        self.fac = 2.0 if grid.half else 1.0     # symmetric half: forces and flows double
        nt, nz = grid.nt, grid.nz
        self.nt, self.nz, self.n = nt, nz, nt * nz
        tf, tc, dt = grid.tf, grid.tc, grid.dt
        zf, zc, dz = grid.zf, grid.zc, grid.dz
        idx = np.arange(self.n).reshape(nz, nt)
        # theta faces: east face of cell j (between j and j+1 mod nt), at tf[j+1]
        self.tfa = np.tile(idx, 1).ravel()
        self.tfb = np.roll(idx, -1, axis=1).ravel()
        dth = np.diff(np.concatenate([tc, [tc[0] + 2 * np.pi]]))
        self.tf_d = np.tile(dth, nz)
        self.tf_len = np.repeat(dz, nt)
        self.tf_cos = np.tile(np.cos(tf[1:]), nz)
        self.tf_sin = np.tile(np.sin(tf[1:]), nz)
        # zeta interior faces between k and k+1
        self.zfa = idx[:-1, :].ravel()
        self.zfb = idx[1:, :].ravel()
        self.zf_d = np.repeat(np.diff(zc), nt)
        self.zf_len = np.tile(dt, nz - 1)
        self.zf_cos = np.tile(np.cos(tc), nz - 1)
        self.zf_sin = np.tile(np.sin(tc), nz - 1)
        # ambient boundary faces (zeta = 0, and zeta = end unless half)
        bc = [idx[0, :]]
        bd = [np.full(nt, zc[0] - zf[0])]
        if not grid.half:
            bc.append(idx[-1, :])
            bd.append(np.full(nt, zf[-1] - zc[-1]))
        self.bc = np.concatenate(bc)
        self.b_d = np.concatenate(bd)
        self.b_len = np.tile(dt, len(bc))
        self.b_cos = np.tile(np.cos(tc), len(bc))
        self.b_sin = np.tile(np.sin(tc), len(bc))
        # cells
        self.area = np.outer(dz, dt).ravel()
        self.c_cos = np.tile(np.cos(tc), nz)
        self.c_sin = np.tile(np.sin(tc), nz)
        # exact force weights int cos dtheta dzeta over each cell
        self.wfx = np.outer(dz, np.sin(tf[1:]) - np.sin(tf[:-1])).ravel()
        self.wfy = np.outer(dz, -(np.cos(tf[1:]) - np.cos(tf[:-1]))).ravel()
        self._build_pattern()
        self.force_scale = pa * R * R * self.fac
        self.mass_scale = pa * pa * h0 ** 3 / (12.0 * mu * rt) * self.fac
        self.src_scale = 3.0 / (h0 ** 3 * l0)          # g_i = src_scale * Cd_i

    # ------------------------------------------------------------------ pattern
    def _build_pattern(self):
        a, b, c = self.tfa, self.tfb, self.zfa
        d = self.zfb
        rows = np.concatenate([a, a, b, b, c, c, d, d, np.arange(self.n)])
        cols = np.concatenate([a, b, a, b, c, d, c, d, np.arange(self.n)])
        key = cols.astype(np.int64) * self.n + rows
        ukey, pos = np.unique(key, return_inverse=True)
        self._pos = pos
        self._nnz = len(ukey)
        ucol = ukey // self.n
        self._indices = (ukey % self.n).astype(np.int32)
        self._indptr = np.searchsorted(ucol, np.arange(self.n + 1)).astype(np.int32)

    def _matrix(self, vals):
        data = np.bincount(self._pos, weights=vals.real, minlength=self._nnz)
        if np.iscomplexobj(vals):
            data = data + 1j * np.bincount(self._pos, weights=vals.imag, minlength=self._nnz)
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))

    # ------------------------------------------------------------------ film
    def film(self, ex, ey):
        """Scaled film thickness at theta faces, zeta faces, boundary faces, cells
        for journal displacement (ex, ey) in metres: h = h0 - ex cos - ey sin.

        Contact is checked analytically: the thinnest film anywhere is h0 - |e|
        (at the angle of e, usually between grid points), so |e| >= h0 raises
        ContactError; a non-finite e raises ValueError naming it."""
        if not (math.isfinite(ex) and math.isfinite(ey)):
            raise ValueError(f"journal displacement must be finite, got e = ({ex}, {ey}) m")
        e = math.hypot(ex, ey)
        if e >= self.h0:
            raise ContactError(f"journal touches the sleeve: |e| = {e:.6g} m >= clearance h0 = {self.h0:.6g} m "
                               f"(minimum film h0 - |e| = {self.h0 - e:.3g} m at "
                               f"{math.degrees(math.atan2(ey, ex)):.2f} deg; e = ({ex:.4g}, {ey:.4g}) m)")
        sx, sy = ex / self.h0, ey / self.h0
        Ht = 1.0 - sx * self.tf_cos - sy * self.tf_sin
        Hz = 1.0 - sx * self.zf_cos - sy * self.zf_sin
        Hb = 1.0 - sx * self.b_cos - sy * self.b_sin
        Hc = 1.0 - sx * self.c_cos - sy * self.c_sin
        return Ht, Hz, Hb, Hc

    def residual(self, P, H, lam, g, ps, jac=True):
        """Residual (net outflow - injection) and, if ``jac``, its Jacobian vals."""
        Ht, Hz, Hb, _ = H
        a, b = self.tfa, self.tfb
        Pa_, Pb_ = P[a], P[b]
        Ht3 = Ht ** 3
        ft = (-Ht3 * (Pb_ * Pb_ - Pa_ * Pa_) / (2 * self.tf_d) + lam * Ht * 0.5 * (Pa_ + Pb_)) * self.tf_len
        c, d = self.zfa, self.zfb
        Pc_, Pd_ = P[c], P[d]
        Hz3 = Hz ** 3
        fz = -Hz3 * (Pd_ * Pd_ - Pc_ * Pc_) / (2 * self.zf_d) * self.zf_len
        Pbc = P[self.bc]
        Hb3 = Hb ** 3
        fb = Hb3 * (Pbc * Pbc - 1.0) / (2 * self.b_d) * self.b_len
        gw = g @ self.W                                   # sum_i g_i W_ic
        gwp = (ps * g) @ self.W                           # sum_i g_i Ps_i W_ic
        src = gwp * P - gw * P * P
        r = (np.bincount(a, ft, self.n) - np.bincount(b, ft, self.n)
             + np.bincount(c, fz, self.n) - np.bincount(d, fz, self.n)
             + np.bincount(self.bc, fb, self.n) - src)
        if not jac:
            return r, None
        dfa = (Ht3 * Pa_ / self.tf_d + 0.5 * lam * Ht) * self.tf_len
        dfb = (-Ht3 * Pb_ / self.tf_d + 0.5 * lam * Ht) * self.tf_len
        dza = Hz3 * Pc_ / self.zf_d * self.zf_len
        dzb = -Hz3 * Pd_ / self.zf_d * self.zf_len
        diag = np.bincount(self.bc, Hb3 * Pbc / self.b_d * self.b_len, self.n) - (gwp - 2 * gw * P)
        vals = np.concatenate([dfa, dfb, -dfa, -dfb, dza, dzb, -dza, -dzb, diag])
        return r, vals

    def solve(self, ex, ey, lam, g, ps, P0=None, tol=1e-10, maxit=60):
        """Steady Newton solve. ``g`` = src_scale * Cd per orifice, ``ps`` =
        absolute supply pressures / Pa per orifice."""
        g = np.asarray(g, float)
        ps = np.asarray(ps, float)
        if not math.isfinite(lam):
            raise ValueError(f"bearing number must be finite, got {lam}")
        if not (np.all(np.isfinite(g)) and np.all(g >= 0)):
            raise ValueError(f"source coefficients must be finite and >= 0, got {g.tolist()}")
        if not (np.all(np.isfinite(ps)) and np.all(ps > 0)):
            raise ValueError(f"supply pressures / Pa must be finite and > 0, got {ps.tolist()}")
        H = self.film(ex, ey)
        if P0 is None:
            P = self.initial_guess(H, g, ps)
        else:
            P = np.array(P0, float).ravel()
        r, vals = self.residual(P, H, lam, g, ps)
        rn = np.abs(r).max()
        # residual scale: total injected + Couette through-flow magnitudes
        scale = max(1.0, float(np.abs((g * ps * ps) @ self.W).sum()), float(lam) * 2 * np.pi)
        it = 0
        last_step = np.inf
        for it in range(1, maxit + 1):  # noqa: B007  (the count is returned after the loop)
            J = self._matrix(vals)
            lu = spla.splu(J, permc_spec=self.permc)
            dP = -lu.solve(r)
            step = 1.0
            low = P + dP < 0.2 * P          # never let a pressure fall by > 80 % in a step
            if np.any(low):
                step = float(np.min(-0.8 * P[low] / dP[low]))
            for _ in range(40):
                Pn = P + step * dP
                rnew, vnew = self.residual(Pn, H, lam, g, ps)
                nn = np.abs(rnew).max()
                if nn < (1 - 1e-4 * step) * rn or nn < tol * scale:
                    break
                step *= 0.5
            last_step = float(np.abs(step * dP).max())
            P, r, vals, rn = Pn, rnew, vnew, nn
            if rn < tol * scale:
                break
        else:
            raise ConvergenceError(f"MRE Newton did not converge in {maxit} iterations "
                                   f"(|r| = {rn:.3e}, scale {scale:.3e})")
        # Jacobian at the converged state, factorised once for reuse by the
        # perturbation solves. If the last Newton correction was below 1e-10 (in
        # P = p/Pa), the factorisation of that step differs from it by < 1e-10
        # relative and is kept instead of refactorising.
        if last_step > 1e-10:
            J = self._matrix(vals)
            lu = spla.splu(J, permc_spec=self.permc)
        return self._state(P, H, lam, g, ps, it, rn, lu, J, ex, ey)

    def initial_guess(self, H, g, ps):
        """Start for Newton: the linear problem for Psi = P^2 without Couette
        flow and with the source linearised as g W (Ps^2 - Psi) / 2 (equal to
        g W P (Ps - P) to first order at P = Ps). Its matrix is an M-matrix, so
        Psi >= 1 and every hole starts near its supply pressure, above Ps/2 where
        the source P (Ps - P) would otherwise make the Newton matrix indefinite."""
        if not np.any(np.asarray(g) > 0):
            return np.ones(self.n)
        one = np.ones(self.n)
        zero = np.zeros_like(np.asarray(g, float))
        r0, vals = self.residual(one, H, 0.0, zero, np.asarray(ps, float))
        M = self._matrix(0.5 * vals)
        gw = g @ self.W
        M = M + sp.diags(0.5 * gw, format="csc")
        Ht, Hz, Hb, _ = H
        rhs = np.bincount(self.bc, Hb ** 3 / (2 * self.b_d) * self.b_len, self.n) \
            + 0.5 * ((g * ps * ps) @ self.W)
        psi = spla.splu(M.tocsc(), permc_spec=self.permc).solve(rhs)
        return np.sqrt(np.maximum(psi, 1.0))

    def _state(self, P, H, lam, g, ps, it, rn, lu, J, ex, ey):
        Pm1 = P - 1.0
        force = -self.force_scale * np.array([Pm1 @ self.wfx, Pm1 @ self.wfy])
        # injected mass per orifice: sum_c g_i W_ic P (Ps_i - P)
        inj = self.mass_scale * g * ((self.W * (P * (ps[:, None] - P))).sum(axis=1))
        Hb = H[2]
        Pbc = P[self.bc]
        edge = self.mass_scale * float(np.sum(Hb ** 3 * (Pbc * Pbc - 1.0) / (2 * self.b_d) * self.b_len))
        return FilmState(P.reshape(self.nz, self.nt), force, inj, edge, it, float(rn), lu, J,
                         ex, ey, lam, g, ps)

    # ------------------------------------------------------------ perturbation
    def d_residual_d_e(self, st: FilmState):
        """d(residual)/d(ex), d(residual)/d(ey) at fixed P and fixed Cd (per metre),
        and d(PH)/de at cells for the squeeze term; returns (rx, ry, phx, phy)."""
        P = st.P.ravel()
        Ht, Hz, Hb, Hc = self.film(st.ex, st.ey)
        a, b = self.tfa, self.tfb
        dft = (-3 * Ht ** 2 * (P[b] ** 2 - P[a] ** 2) / (2 * self.tf_d) + st.lam * 0.5 * (P[a] + P[b])) * self.tf_len
        c, d = self.zfa, self.zfb
        dfz = -3 * Hz ** 2 * (P[d] ** 2 - P[c] ** 2) / (2 * self.zf_d) * self.zf_len
        Pbc = P[self.bc]
        dfb = 3 * Hb ** 2 * (Pbc ** 2 - 1.0) / (2 * self.b_d) * self.b_len
        out = []
        for ct, cz, cb in ((self.tf_cos, self.zf_cos, self.b_cos), (self.tf_sin, self.zf_sin, self.b_sin)):
            wt, wz, wb = dft * (-ct / self.h0), dfz * (-cz / self.h0), dfb * (-cb / self.h0)
            out.append(np.bincount(a, wt, self.n) - np.bincount(b, wt, self.n)
                       + np.bincount(c, wz, self.n) - np.bincount(d, wz, self.n)
                       + np.bincount(self.bc, wb, self.n))
        phx = P * (-self.c_cos / self.h0)
        phy = P * (-self.c_sin / self.h0)
        return out[0], out[1], phx, phy, Hc

    def d_residual_d_g(self, st: FilmState):
        """d(residual)/d(g_i) (n_orifices x n), g_i = src_scale * Cd_i."""
        P = st.P.ravel()
        assert st.ps is not None, "a solved film state carries its supply pressures"
        return -(self.W * (P * (st.ps[:, None] - P)))

    def force_of(self, dP):
        """Force perturbation (N) from a scaled pressure perturbation (n,) or (n, m)."""
        return -self.force_scale * np.stack([self.wfx @ dP, self.wfy @ dP])

    def impedance(self, st: FilmState, sigma_per_omega: float, omega: float, dg_de=None):
        """Z = K + i omega D (2x2, N/m) = -dF/de for harmonic journal motion of
        frequency ``omega`` (rad/s). ``dg_de`` (n_orifices x 2): dependence of
        the source coefficients on the displacement (Cd(e, u) model).
        For omega == 0 returns K and the limit D = lim Im(Z)/omega instead."""
        rx, ry, phx, phy, Hc = self.d_residual_d_e(st)
        rhs = np.stack([rx, ry], axis=1)
        if dg_de is not None:
            rhs = rhs + self.d_residual_d_g(st).T @ np.asarray(dg_de)
        ph = np.stack([phx, phy], axis=1)
        c = sigma_per_omega * self.area          # storage coefficient per cell per (rad/s)
        if omega == 0.0:
            P0 = st.lu.solve(-rhs)                                   # dP/de, static
            P1 = st.lu.solve(-(c[:, None] * (Hc[:, None] * P0 + ph)))  # d/d(i omega)
            K = -self.force_of(P0)
            D = -self.force_of(P1)
            return K, D
        J = st.jac + sp.diags(1j * omega * c * Hc, format="csc")
        lu = spla.splu(J.tocsc(), permc_spec=self.permc)
        Pz = lu.solve(-(rhs + 1j * omega * c[:, None] * ph).astype(complex))
        Z = -self.force_of(Pz)
        return Z.real, Z.imag / omega

    def source_sensitivity(self, st: FilmState):
        """dF/dg_i (2 x n_orifices): static force change per unit source coefficient."""
        rg = self.d_residual_d_g(st)           # (m, n)
        dP = st.lu.solve(-rg.T)                # (n, m)
        return self.force_of(dP)

"""Fixed reduced (Ritz) basis of an assembled rotor model, projected once.

The basis ``T`` (ndof x r) is built from the model's own matrices, so it works for
any :class:`~.assembly.RotorModel` (any shaft, discs, supports, bearing nodes):

1. the ``n_k`` lowest undamped modes of ``(K_hat, M)``, ``K_hat = K_s + K_ref``, where
   ``K_ref`` puts on each bearing DOF a spring equal to the bearings' mean direct
   stiffness at standstill (a mass shift keeps ``K_hat`` definite for a free shaft);
2. static attachment vectors ``K_hat^-1 e_j`` for every DOF ``j`` on which a bearing
   acts: any bearing stiffness or damping is then represented exactly in statics;
3. gyroscopic correction vectors ``K_hat^-1 G phi_i`` of the ``n_g`` lowest modes (the
   first-order change of those modes with spin).

They are orthonormalised and Ritz-diagonalised, ``T^T M T = I``. Per speed only
r x r matrices are formed, ``K_r = T^T K T`` and ``C_r = T^T C T`` with the bearing
terms projected through the few rows of ``T`` at the bearing DOFs, and the 2r-state
eigenproblem of ``lambda^2 x + lambda C_r x + K_r x = 0`` is solved.

Check (a posteriori, per mode). The complement ``S`` of ``range(T)`` is taken
``K_hat``-orthogonal to it, so ``S`` has no displacement at the bearing DOFs: the
condensed complement ``Q_SS(lambda) = S^T (lambda^2 M + lambda Omega G + K_s) S`` holds no
bearing terms. With the reduced right/left vectors lifted, ``x = T x_r``, ``y = T y_r``,
and the full residuals ``r = Q(lambda) x``, ``s = Q(lambda)^H y``
(``Q = lambda^2 M + lambda C + K``), eliminating ``S`` exactly moves the eigenvalue by,
to first order in the condensed term,

    |d lambda| = |(S^T s)^H Q_SS^-1 (S^T r)| / |y^H Q'(lambda) x|
              <= |S^T r| |S^T s| / (|y^H Q'(lambda) x| (w_g^2 - |lambda|^2 - |lambda| Omega |G_SS|))

(``S^T M S = I``; ``w_g`` the lowest undamped frequency of the complement). A mode is
accepted when this bound, relative to ``|lambda|``, is below ``tol`` and the gap is
positive; otherwise the caller falls back to the full solve (:func:`.modal.modal`
with ``method="reduced"`` does so per speed).

Public API (documented for re-use, e.g. by a transient plant on this basis)::

    rr = ReducedRotor.of(model, n_modes=8)    # cached on the model per bearing-node set
    rr.T, rr.r                                 # basis (ndof x r), its size
    Kr, Cr = rr.matrices(Omega, omega, bearings)   # reduced K, C (M_r = I), N/m, N s/m
    rr.rows(dofs)                              # rows of T at given global DOFs (forces in,
                                               # displacements out: q[dofs] = rows @ q_r)
    rr.expand(q_r)                             # q = T q_r
    rr.modes(Omega, n, omega, bearings)        # (lam, shapes, estimate) or None if the check fails
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .assembly import RotorModel

__all__ = ["ReducedRotor", "ReducedBasisError", "DEFAULT_TOL"]

#: accepted relative eigenvalue error bound: 10x below the 0.1 % asked of the first
#: modes (issue 10), so a mode that passes is far inside it
DEFAULT_TOL = 1e-4


class ReducedBasisError(RuntimeError):
    """The reduced basis cannot represent this model (e.g. singular mass matrix)."""


def _bearing_dofs(model, bearings) -> np.ndarray:
    """Global DOFs on which the bearings (or any speed-dependent term) act: the
    translations of each bearing node plus the nonzero pattern of the bearing
    matrices at standstill and at an arbitrary speed."""
    d: set[int] = set()
    for b in bearings:
        d.update((4 * b.node, 4 * b.node + 1))
    for W in (0.0, 1000.0):
        Kb, Db = model.bearing_matrices(W, None, bearings)
        nz = np.nonzero(np.any(Kb != 0, axis=0) | np.any(Kb != 0, axis=1)
                        | np.any(Db != 0, axis=0) | np.any(Db != 0, axis=1))[0]
        d.update(int(i) for i in nz)
    return np.array(sorted(d), int)


class ReducedRotor:
    """Ritz basis of ``model`` for its first ``n_modes`` modes (see module doc).

    ``n_k`` (default ``n_modes + 4``) undamped modes and ``n_g`` (default
    ``max(2, n_modes // 4)``) gyroscopic vectors; ``bearings`` (default the model's)
    fix the bearing DOFs and the reference stiffness."""

    def __init__(self, model, n_modes: int = 8, *, bearings=None, n_k: int | None = None,
                 n_g: int | None = None):
        bl = list(model.bearings if bearings is None else bearings)
        n = model.ndof
        n_k = n_modes + 4 if n_k is None else n_k
        n_g = min(max(2, n_modes // 4), n_k) if n_g is None else n_g
        self.model, self.n_modes = model, n_modes
        self._mkg = (model.M.copy(), model.K_shaft.copy(), model.G.copy())
        self.dofs = _bearing_dofs(model, bl)
        M, Ks, G = model.M, model.K_shaft, model.G
        kref = np.zeros(n)
        for b in bl:
            K, _ = b.coefficients(0.0, 0.0)
            kref[4 * b.node:4 * b.node + 2] += np.mean(np.abs(np.diag(K)))
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError as e:
            raise ReducedBasisError(f"mass matrix not positive definite: {e}") from None
        Kh = Ks + np.diag(kref)
        shift = 0.0
        try:
            np.linalg.cholesky(Kh)
        except np.linalg.LinAlgError:       # free (or under-supported) shaft: mass shift
            shift = 1e-6 * float(np.max(np.diag(Ks) / np.diag(M)))
            Kh = Kh + shift * M
        w2, Phi = sla.eigh(Kh, M)
        nd = len(self.dofs)
        if n_k + nd + n_g >= n:
            raise ReducedBasisError(f"basis of {n_k + nd + n_g} vectors is not smaller than {n} DOFs")
        E = np.zeros((n, nd))
        E[self.dofs, np.arange(nd)] = 1.0
        cols = [Phi[:, :n_k], sla.solve(Kh, E, assume_a="pos")]
        if n_g:
            cols.append(sla.solve(Kh, G @ Phi[:, :n_g], assume_a="pos"))
        Q, _ = np.linalg.qr(np.hstack(cols))
        _, Y = sla.eigh(Q.T @ Kh @ Q, Q.T @ M @ Q)
        T = Q @ Y                                        # T^T M T = I, T^T Kh T = diag
        self.T, self.r = T, T.shape[1]
        self.Td = T[self.dofs]
        self.Kr_shaft = T.T @ Ks @ T
        self.Gr = T.T @ G @ T
        self._ix = np.ix_(self.dofs, self.dofs)
        self._plain = type(model).matrices is RotorModel.matrices
        # K_hat-orthogonal complement, M-orthonormal: zero displacement at the bearing DOFs
        S = sla.null_space(T.T @ Kh)
        ws2, Z = sla.eigh(S.T @ Kh @ S, S.T @ M @ S)
        S = S @ Z
        self.w_gap = float(np.sqrt(max(ws2[0] - shift, 0.0)))     # rad/s
        self.G_SS_norm = float(np.linalg.norm(S.T @ G @ S, 2))
        self._SMT, self._SGT, self._SKT = S.T @ M @ T, S.T @ G @ T, S.T @ Ks @ T
        self.w_basis = np.sqrt(np.clip(w2[:n_k] - shift, 0.0, None))  # rad/s, the kept modes
        self._tr = (T[0::4], T[1::4])                                  # translation rows

    # ------------------------------------------------------------------ cache
    @classmethod
    def of(cls, model, n_modes: int = 8, bearings=None) -> ReducedRotor:
        """The basis of ``model`` for ``n_modes`` modes and these bearings' nodes,
        built on first use and kept on the model (``model._reduced_bases``); rebuilt
        if the model's M, K_s or G changed since."""
        bl = model.bearings if bearings is None else bearings
        key = (n_modes, tuple(sorted({b.node for b in bl})))
        per = model.__dict__.setdefault("_reduced_bases", {})
        rr = per.get(key)
        if rr is None or not rr._same_model():
            rr = per[key] = cls(model, n_modes, bearings=bl)
        return rr

    def _same_model(self) -> bool:
        m = self.model
        return all(a is b or np.array_equal(a, b)
                   for a, b in zip(self._mkg, (m.M, m.K_shaft, m.G)))

    # ------------------------------------------------------------------ matrices
    def matrices(self, Omega: float, omega: float | None = None, bearings=None):
        """Reduced ``(K_r, C_r)`` at spin ``Omega`` and whirl ``omega`` (rad/s); the
        reduced mass is the identity: ``q_r'' + C_r q_r' + K_r q_r = T^T f``. The
        bearing terms are those of ``model.matrices`` (any model); raises
        :class:`ReducedBasisError` if they act outside the basis' bearing DOFs."""
        m = self.model
        if self._plain:               # RotorModel.matrices: K = K_s + K_b, C = D_b + Omega G
            dK, dC = m.bearing_matrices(Omega, omega, bearings)
        else:                         # a model that extends matrices(): take its terms
            _, K, C = m.matrices(Omega, omega, bearings)
            dK, dC = K - m.K_shaft, C - Omega * m.G
        dKd, dCd = dK[self._ix], dC[self._ix]
        if (np.count_nonzero(dK) != np.count_nonzero(dKd)
                or np.count_nonzero(dC) != np.count_nonzero(dCd)):
            raise ReducedBasisError("bearing terms outside the DOFs the basis was built for")
        Td = self.Td
        return self.Kr_shaft + Td.T @ dKd @ Td, Omega * self.Gr + Td.T @ dCd @ Td

    def state_matrix(self, Omega: float, omega: float | None = None, bearings=None):
        """First-order ``A_r`` (2r square) for ``z_r = [q_r, q_r']``."""
        Kr, Cr = self.matrices(Omega, omega, bearings)
        return _companion(Kr, Cr)

    def rows(self, dofs) -> np.ndarray:
        """Rows of ``T`` at the global ``dofs``: ``q[dofs] = rows @ q_r`` and a force
        ``f`` on those DOFs enters as ``rows.T @ f``."""
        return self.T[np.asarray(dofs, int)]

    def expand(self, q_r) -> np.ndarray:
        """Full DOF vector(s) ``T q_r``."""
        return self.T @ np.asarray(q_r)

    # ------------------------------------------------------------------ modes
    def eigenvalues(self, Omega: float, omega: float | None = None, bearings=None) -> np.ndarray:
        """All 2r eigenvalues of the reduced model (unsorted), no check."""
        return np.linalg.eigvals(self.state_matrix(Omega, omega, bearings))

    def modes(self, Omega: float, n: int, omega: float | None = None, bearings=None,
              tol: float = DEFAULT_TOL, min_freq_hz: float = 1e-6):
        """First ``n`` modes at one speed: see :meth:`modes_many`."""
        return self.modes_many([Omega], n, None if omega is None else [omega], bearings,
                               tol, min_freq_hz)[0]

    def modes_many(self, Omegas, n: int, omegas=None, bearings=None, tol: float = DEFAULT_TOL,
                   min_freq_hz: float = 1e-6):
        """First ``n`` modes (``Im lambda > 2 pi min_freq_hz``, sorted by ``Im``) at each
        spin speed of ``Omegas`` (whirl ``omegas``, default synchronous), solved as one
        batch: eigenvalues of the 2r-state companion matrices, then right and left
        vectors of the wanted modes by inverse iteration, then the checks. Per speed
        ``(lam (n,), shapes (ndof, n), estimate (n,), n_real)`` when every mode passes
        the check (module doc), else ``None`` (the caller solves the full model)."""
        Om = np.atleast_1d(np.asarray(Omegas, float))
        ns, r = Om.size, self.r
        Kr = np.empty((ns, r, r))
        Cr = np.empty((ns, r, r))
        for k, W in enumerate(Om):
            Kr[k], Cr[k] = self.matrices(W, None if omegas is None else omegas[k], bearings)
        A = np.zeros((ns, 2 * r, 2 * r))
        A[:, :r, r:] = np.eye(r)
        A[:, r:, :r] = -Kr
        A[:, r:, r:] = -Cr
        lam_all = np.linalg.eigvals(A)
        w0 = 2 * np.pi * min_freq_hz
        out: list = [None] * ns
        ok, lams, nreal = [], [], []
        for k in range(ns):
            la = lam_all[k]
            idx = np.nonzero(la.imag > w0)[0]
            if idx.size < n:
                continue
            ok.append(k)
            lams.append(la[idx[np.argsort(la[idx].imag)][:n]])
            nreal.append(int(np.sum(np.abs(la.imag) <= w0)))
        if not ok:
            return out
        sel = np.array(ok)
        lam = np.array(lams)                                        # (nk, n)
        X, Y = _qep_vectors(Kr[sel], Cr[sel], lam)                  # (nk, r, n)
        est = self._estimate(lam, X, Y, Om[sel])                    # (nk, n)
        shapes = self.T @ X                                          # (nk, ndof, n)
        for j, k in enumerate(ok):
            if np.all(est[j] <= tol):
                out[k] = (lam[j], shapes[j], est[j], nreal[j])
        return out

    def _estimate(self, lam, X, Y, Om):
        """Relative eigenvalue error bound of each mode (module doc); inf where the
        complement gap is not positive. The bearing terms vanish on the complement, so
        ``S^T r = S^T M T X lam^2 + Omega S^T G T X lam + S^T K_s T X`` (and the
        conjugate form for the left residual); the vectors are scaled to
        ``y^H Q' x = 1``."""
        l1 = lam[:, None, :]
        lc = np.conj(l1)
        W = Om[:, None, None]
        SMT, SGT, SKT = self._SMT, self._SGT, self._SKT
        Ra = SMT @ (X * l1 * l1) + SGT @ (X * (W * l1)) + SKT @ X
        Rb = SMT @ (Y * lc * lc) - SGT @ (Y * (W * lc)) + SKT @ Y
        a = np.linalg.norm(Ra, axis=1)
        b = np.linalg.norm(Rb, axis=1)
        al = np.abs(lam)
        gap = self.w_gap ** 2 - al ** 2 - al * np.abs(Om)[:, None] * self.G_SS_norm
        with np.errstate(divide="ignore", invalid="ignore"):
            est = a * b / (gap * al)
        return np.where(gap > 0, est, np.inf)


def _companion(Kr, Cr):
    r = Kr.shape[0]
    A = np.zeros((2 * r, 2 * r))
    A[:r, r:] = np.eye(r)
    A[r:, :r] = -Kr
    A[r:, r:] = -Cr
    return A


def _qep_vectors(Kr, Cr, lam):
    """Right and left null vectors of ``lam^2 I + lam C_r + K_r`` for each speed
    (``Kr``, ``Cr``: (ns, r, r)) and eigenvalue (``lam``: (ns, n)), by one step of
    inverse iteration at a shift 1e-9 |lam| off the eigenvalue (the other directions
    are damped by about 1e-9 relative to the gap), as one batch; returns ``(X, Y)``
    (ns, r, n) scaled so that ``y^H (2 lam I + C_r) x = 1``."""
    ns, r, _ = Kr.shape
    ls = lam * (1 + 1e-9) + 1e-9 * np.abs(lam) * 1j
    P = (ls * ls)[:, :, None, None] * np.eye(r) + ls[:, :, None, None] * Cr[:, None]
    P += Kr[:, None]                                                     # (ns, n, r, r)
    b0 = np.random.default_rng(12345).standard_normal((r, 2)) @ np.array([1.0, 1j])
    B = np.broadcast_to(b0[:, None], P.shape[:2] + (r, 1))
    X = np.swapaxes(np.linalg.solve(P, B)[..., 0], 1, 2)                 # (ns, r, n)
    Y = np.swapaxes(np.linalg.solve(np.conj(np.swapaxes(P, -1, -2)), B)[..., 0], 1, 2)
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    d = np.sum(np.conj(Y) * (2 * lam[:, None, :] * X + Cr @ X), axis=1)   # (ns, n)
    return X, Y / np.conj(d)[:, None, :]

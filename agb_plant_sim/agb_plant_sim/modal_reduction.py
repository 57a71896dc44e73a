"""Per-speed modal reduction of a speed-scheduled LTI model, with static residual.

For a family ``z' = A_i z + E f``, ``y = C z`` on a speed grid (here the 144-state FE
rotor on the linearised film, ``fe_plant``), each ``A_i`` keeps its modes with
``|lambda| <= 2 pi cutoff_hz`` (complex pairs and real roots; the rest is truncated):

    zeta' = A_r,i zeta + B_r,i f,     y = C_r,i zeta + D_i f,

with ``A_r,i`` (r x r, real) the restriction of ``A_i`` to its kept invariant
subspace (eigenvalues exactly the kept ones), ``B_r,i`` the oblique projection of ``E``
along the truncated modes, and the static residual ``D_i = -C A_i^-1 E + C_r A_r^-1 B_r``:
the quasi-static response of the truncated modes, so that the reduced model has the
full model's static gain exactly (modal truncation with static correction, the mode
acceleration method; Craig & Kurdila 2006, ch. 11).

Coordinates. Individual eigenvectors are not smooth in speed (at standstill the two
planes' modes are planar and nearly degenerate, with spin they turn circular), but the
kept invariant subspace is, as long as the cut-off lies in a gap of the spectrum. The
basis at each grid speed is the kept spectral projector applied to the previous
speed's basis, ``U_i = P_i U_{i-1}`` (``U_0`` orthonormal), so ``zeta`` means nearly the
same motion at neighbouring speeds and a step between two grid speeds may blend the two
grid models' updates, as ``fe_plant`` does. The reduced model at every grid speed is
a similarity transform of the modal truncation: its transfer function is exact.

All of this is done on the model balanced once by a diagonal similarity (which leaves
every transfer function unchanged).

Discrete time: exact zero-order hold of each reduced model (``discretize.zoh``); the
residual acts on the input held over the last step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from agb_common.discretize import zoh

__all__ = ["ModalModel", "reduce_modal", "ModeCountError"]

#: least cosine accepted of the largest principal angle between neighbouring grid
#: speeds' kept subspaces (a smaller one means the subspace turned: refine the grid)
COS_MIN = 0.9


class ModeCountError(ValueError):
    """The cut-off does not keep the same modes at every grid speed."""


@dataclass
class ModalModel:
    """Reduced models on the speed grid: ``Ar`` (ns, r, r), ``Br`` (ns, r, nf), ``Cr``
    (ns, ny, r), static residual ``D`` (ns, ny, nf); ``lam`` (ns, m) the kept eigenvalues
    with ``Im >= 0``; ``n_full`` states of the full model."""
    speeds: np.ndarray
    Ar: np.ndarray
    Br: np.ndarray
    Cr: np.ndarray
    D: np.ndarray
    lam: np.ndarray
    cutoff_hz: float
    n_full: int

    @property
    def r(self) -> int:
        return int(self.Ar.shape[1])

    def frf(self, i: int, freqs_hz: ArrayLike, residual: bool = True) -> np.ndarray:
        """Continuous FRF ``H(i w)`` (nw, ny, nf) of the reduced model at grid speed ``i``."""
        s = 2j * np.pi * np.asarray(freqs_hz, float)
        eye = np.eye(self.r)
        H = np.array([self.Cr[i] @ np.linalg.solve(x * eye - self.Ar[i], self.Br[i]) for x in s])
        return H + (self.D[i][None] if residual else 0.0)

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Ad, Bd)`` per grid speed, exact zero-order hold over ``dt``."""
        out = [zoh(self.Ar[i], self.Br[i], dt) for i in range(len(self.speeds))]
        return np.array([a for a, _ in out]), np.array([b for _, b in out])

    def dfrf(self, i: int, freqs_hz: ArrayLike, dt: float) -> np.ndarray:
        """FRF (nw, ny, nf) of the discrete reduced model at grid speed ``i`` as stepped
        (``zeta_{k+1} = Ad zeta_k + Bd f_k``, ``y_{k+1} = Cr zeta_{k+1} + D f_k``)."""
        Ad, Bd = zoh(self.Ar[i], self.Br[i], dt)
        z = np.exp(2j * np.pi * np.asarray(freqs_hz, float) * dt)
        eye = np.eye(self.r)
        H = np.array([self.Cr[i] @ np.linalg.solve(x * eye - Ad, Bd) for x in z])
        out: np.ndarray = H + self.D[i][None] / z[:, None, None]
        return out


def _kept_subspace(A: np.ndarray, cutoff_w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal real bases ``(R, L)`` (n x r) of the right and left invariant
    subspaces of the modes with ``|lambda| <= cutoff_w``, from ordered real Schur
    forms (well conditioned also for the nearly degenerate pairs of an axisymmetric
    rotor at standstill, whose eigenvectors are nearly parallel), and those
    eigenvalues with ``Im >= 0``, sorted by modulus."""
    def inside(re: float, im: float) -> bool:
        return re * re + im * im <= cutoff_w * cutoff_w

    T, Z, r = sla.schur(A, output="real", sort=inside)
    _, Zl, rl = sla.schur(A.T, output="real", sort=inside)
    if rl != r:
        raise ModeCountError(f"left and right kept subspaces differ ({rl} vs {r} states)")
    lam = sla.eigvals(T[:r, :r])
    lam = lam[lam.imag >= 0]
    return Z[:, :r], Zl[:, :r], lam[np.argsort(np.abs(lam))]


def reduce_modal(As: ArrayLike, E: ArrayLike, C: ArrayLike, speeds: ArrayLike, cutoff_hz: float) -> ModalModel:
    """Modal reduction (module doc) of ``z' = As[i] z + E f``, ``y = C z`` at each grid
    speed ``speeds[i]``; ``E`` (n, nf) and ``C`` (ny, n) speed independent. Raises
    :class:`ModeCountError` when the cut-off keeps a different number of modes at
    different speeds (a mode crosses it: choose a cut-off in a gap of the spectrum) or
    the kept subspace turns too much between grid speeds."""
    A_b = np.asarray(As, float)
    sp = np.asarray(speeds, float)
    ns, n = A_b.shape[0], A_b.shape[1]
    cw = 2 * np.pi * cutoff_hz
    # one diagonal similarity for all speeds (LAPACK balancing of the first): the
    # position and velocity states differ in scale by the frequencies (~1e4), which
    # would make the Schur reordering inaccurate and the subspace angles meaningless
    sc: np.ndarray                 # the balancing scale (scipy is untyped)
    _, (sc, _) = sla.matrix_balance(A_b[0], permute=False, separate=True)
    A_b = A_b * sc[None, None, :] / sc[None, :, None]
    E_b = np.asarray(E, float) / sc[:, None]
    C_b = np.asarray(C, float) * sc[None, :]
    Ar, Br, Cr, D, lams = [], [], [], [], []
    U: np.ndarray | None = None
    for i in range(ns):
        R, L, lam_k = _kept_subspace(A_b[i], cw)
        if i and U is not None and R.shape[1] != U.shape[1]:     # U is set from i = 1 on
            raise ModeCountError(
                f"cut-off {cutoff_hz:g} Hz keeps {U.shape[1]} states at {sp[0]:g} but {R.shape[1]} "
                f"at {sp[i]:g}: a mode crosses it; choose a cut-off in a gap of the spectrum")
        if R.shape[1] == 0:
            raise ModeCountError(f"cut-off {cutoff_hz:g} Hz keeps no mode at {sp[i]:g}")
        # oblique projector onto span R along the truncated modes: P = R (L^T R)^-1 L^T
        LR = L.T @ R
        if U is None:
            U = R
        else:
            cos = np.linalg.svd(R.T @ np.linalg.qr(U)[0], compute_uv=False).min()
            if cos < COS_MIN:
                raise ModeCountError(f"the kept modes at {sp[i]:g} are not those at {sp[i - 1]:g} "
                                     f"(largest principal angle {np.degrees(np.arccos(cos)):.0f} deg): refine the grid")
            U = R @ np.linalg.solve(LR, L.T @ U)       # P_i U_{i-1}
        # restriction to span U: A U = U A_r, E -> B_r along the truncated modes
        LU = L.T @ U
        a_r = np.linalg.solve(LU, L.T @ A_b[i] @ U)
        b_r = np.linalg.solve(LU, L.T @ E_b)
        c_r = C_b @ U
        static_full = -C_b @ np.linalg.solve(A_b[i], E_b)
        static_kept = -c_r @ np.linalg.solve(a_r, b_r)
        Ar.append(a_r)
        Br.append(b_r)
        Cr.append(c_r)
        D.append(static_full - static_kept)
        lams.append(lam_k)
    return ModalModel(sp, np.array(Ar), np.array(Br), np.array(Cr),
                      np.array(D), np.array(lams), float(cutoff_hz), n)

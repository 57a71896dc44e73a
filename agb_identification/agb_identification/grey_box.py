"""Grey-box identification of an equivalent 2-DOF rotor model (J2, J3).

Model (J2 eq. 8 reduced to the disc): ``M q'' + C q' + K q = f`` with
``q = [X, Y]`` the disc displacement [m] (X vertical, down) and ``f`` the
measured hammer force [N]; M, C, K are 2x2 (the thesis' 12 unknowns: C and K
are general, so gyroscopic and cross-coupled film effects are condensed into
them, and the identified coefficients have no physical meaning of their own;
only the eigenvalues do, J2 appendix).

Prediction error method, output-error form (Ljung; J2 Fig. 14): the model is
simulated *exactly* at the sample time Ts by the zero-order hold of the
measured force (matrix exponential of the augmented 6x6 matrix; the force is
taken constant over each sample, which is also how the simulated rig applies
it), from an initial state fitted per record (it enters linearly and is
solved by linear least squares at every parameter vector: variable
projection; it absorbs residual vibration from an earlier impact), and the
residual ``y_measured - y_model`` of all records and
both channels is minimised by ``scipy.optimize.least_squares`` (trust-region
reflective, 2-point Jacobian). Each record's residual is divided by the RMS of
its measured response, so the vertical and the horizontal impact weigh the same.

Parametrisation (all O(1) after scaling by the initial guess' modal mass m0 and
circular frequency w0):

* ``M = m0 (L L^T + s J)``, ``L`` lower triangular with log-diagonal (3
  numbers), ``J = [[0, 1], [-1, 0]]``, ``s`` the skew part (1 number): the
  symmetric part of M is positive definite by construction, so M is always
  invertible, and M still has the thesis' four free coefficients;
  ``symmetric_mass=True`` drops ``s`` (11 unknowns);
* ``C = m0 w0 C~`` and ``K = m0 w0^2 K~`` with C~, K~ free 2x2 (8 numbers).

Initial guess (J2/J3): decoupled vertical and horizontal modes, cross terms
zero; for each direction the FRF ``H = Y/F`` of the impact in that direction is
computed with a zero-padded FFT, its peak in the hammer band gives ``fn``, the
half-power points give ``zeta = (f2 - f1) / (2 fn)``, and the peak height
``|H| = 1 / (2 zeta k)`` the modal stiffness ``k``; ``m = k / wn^2``,
``c = 2 zeta m wn``.

Convergence (J2/J3: "until the parameters change by less than 1 %"): the
trust-region step stops when ``|dx| < tol (tol + |x|)`` on the scaled
parameter vector (``xtol = tol``, default 0.01), or when the cost changes by
less than ``tol**2`` relatively; ``max_iter`` bounds the Jacobian evaluations.

Outputs (thesis eqs. 3.11-3.12, J2 eqs. 9-10): for each complex pair of the
4x4 state matrix ``lambda = lR + i lI``, ``fn = lI / 2 pi`` (the damped natural
frequency) and ``zeta = -lR / |lambda|``; the whirl of each mode from its
shape ``(X, Y)``: whirl ratio ``r = 2 Im(X conj Y) / (|X|^2 + |Y|^2)`` (+1
circular forward, -1 circular backward, as ``rotor/modal.py``); at standstill
there is no whirl direction and the label is ``""`` (planar).

Fit quality: MATLAB ``compare``'s normalised RMS fit
``100 (1 - |y - y^| / |y - mean y|)`` per record and channel, and per record
over both channels stacked (``fit_quality`` is the mean of the latter over the
records: a cross channel without response cannot make it meaningless).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from agb_common.discretize import zoh as _zoh

__all__ = ["ImpactRecord", "GreyBoxResult", "zoh", "simulate", "state_matrix", "modes",
           "nrmse_fit", "initial_guess", "identify", "IdentificationError"]


class IdentificationError(ValueError):
    """The records cannot be identified (missing, empty, non-finite, no excitation)."""


@dataclass
class ImpactRecord:
    """One impact: force ``(N, 2)`` [N] applied over sample k (zero-order hold)
    and disc response ``(N, 2)`` [m] at sample k, from rest at k = 0."""
    force: np.ndarray
    response: np.ndarray
    label: str = ""

    def __post_init__(self):
        self.force = np.atleast_2d(np.asarray(self.force, float))
        self.response = np.atleast_2d(np.asarray(self.response, float))
        if self.force.ndim != 2 or self.force.shape[1] != 2 or self.force.shape != self.response.shape:
            raise IdentificationError(f"record {self.label!r}: force {self.force.shape} and response "
                                      f"{self.response.shape} must both be (N, 2)")
        if self.force.shape[0] < 8:
            raise IdentificationError(f"record {self.label!r} has {self.force.shape[0]} samples; need >= 8")
        if not (np.all(np.isfinite(self.force)) and np.all(np.isfinite(self.response))):
            raise IdentificationError(f"record {self.label!r} has non-finite samples")

    @property
    def direction(self) -> int:
        """0 if the impact is mainly vertical (X), 1 if horizontal (Y)."""
        return int(np.argmax(np.sum(self.force ** 2, axis=0)))


_J = np.array([[0.0, 1.0], [-1.0, 0.0]])


def state_matrix(M, C, K):
    """(A, B) of ``z = [q, q']``: ``z' = A z + B f``."""
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((2, 2)), Minv])
    return A, B


def zoh(M, C, K, dt):
    """Exact zero-order-hold discretisation (Ad, Bd) at sample time ``dt``."""
    return _zoh(*state_matrix(M, C, K), dt)


def simulate(M, C, K, force, dt, z0=None) -> np.ndarray:
    """Disc response ``(N, 2)`` to the force ``(N, 2)`` held over each sample:
    ``z[k+1] = Ad z[k] + Bd f[k]``, ``y[k] = z[k][:2]``, from ``z[0] = z0``
    (default rest).

    Run in modal coordinates (diagonalised Ad, one complex first-order filter
    per eigenvalue, ``scipy.signal.lfilter``): exact and fast; falls back to
    the state recursion when Ad is (nearly) defective."""
    y, basis = _simulate(M, C, K, force, dt, z0 is not None)
    return y if z0 is None else y + basis @ np.asarray(z0, float)


def _simulate(M, C, K, force, dt, want_basis: bool):
    """(forced response (N, 2), free-response basis (N, 2, 4) or None): column j of
    the basis is the output from ``z[0] = e_j`` without force."""
    force = np.asarray(force, float)
    n = force.shape[0]
    Ad, Bd = zoh(M, C, K, dt)
    mu, V = np.linalg.eig(Ad)
    if np.linalg.cond(V) < 1e8:
        Vinv = np.linalg.inv(V)
        u = force @ (Vinv @ Bd).T                    # (N, 4) modal inputs
        eta = np.empty_like(u)
        for j in range(4):
            eta[:, j] = lfilter([0.0, 1.0], [1.0, -mu[j]], u[:, j])
        y = np.real(eta @ V[:2].T)
        basis = None
        if want_basis:
            powers = mu[None, :] ** np.arange(n)[:, None]            # (N, 4)
            basis = np.real((V[None, :2, :] * powers[:, None, :]) @ Vinv)   # (N, 2, 4)
        return y, basis
    z = np.zeros(4)
    y = np.empty((n, 2))
    for k in range(n):
        y[k] = z[:2]
        z = Ad @ z + Bd @ force[k]
    basis = None
    if want_basis:
        basis = np.empty((n, 2, 4))
        P = np.eye(4)
        for k in range(n):
            basis[k] = P[:2]
            P = Ad @ P
    return y, basis


def nrmse_fit(y, yhat) -> float:
    """MATLAB ``compare`` fit [%]: ``100 (1 - |y - y^| / |y - mean y|)``."""
    y, yhat = np.asarray(y, float), np.asarray(yhat, float)
    den = np.linalg.norm(y - y.mean())
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den)) if den > 0 else float("nan")


def modes(M, C, K, omega: float = 0.0, whirl_tol: float = 1e-3):
    """Eigenvalues (Im > 0, sorted by Im), fn [Hz] = Im / 2 pi, zeta = -Re/|.|,
    whirl ratios and labels ("forward"/"backward"; "" at omega = 0 or
    |ratio| < whirl_tol) of ``M q'' + C q' + K q = 0``."""
    A, _ = state_matrix(M, C, K)
    lam, V = np.linalg.eig(A)
    keep = np.nonzero(lam.imag > 1e-9 * np.abs(lam).max())[0]
    keep = keep[np.argsort(lam[keep].imag)]
    lam, X = lam[keep], V[0, keep]
    Y = V[1, keep]
    den = np.abs(X) ** 2 + np.abs(Y) ** 2
    ratio = 2 * np.imag(X * np.conj(Y)) / np.where(den > 0, den, 1.0)
    labels = []
    for r in ratio:
        if abs(omega) < 1e-6 or abs(r) < whirl_tol:
            labels.append("")
        else:
            labels.append("forward" if r > 0 else "backward")
    return lam, lam.imag / (2 * np.pi), -lam.real / np.abs(lam), ratio, labels


# -- initial guess -----------------------------------------------------------------

def _half_power(freqs, mag, i_pk):
    """Half-power bandwidth around peak ``i_pk`` (linear interpolation)."""
    target = mag[i_pk] / math.sqrt(2.0)
    lo = i_pk
    while lo > 0 and mag[lo] > target:
        lo -= 1
    hi = i_pk
    while hi < len(mag) - 1 and mag[hi] > target:
        hi += 1
    if mag[lo] > target or mag[hi] > target:
        return None
    f1 = np.interp(target, [mag[lo], mag[lo + 1]], [freqs[lo], freqs[lo + 1]])
    f2 = np.interp(target, [mag[hi], mag[hi - 1]], [freqs[hi], freqs[hi - 1]])
    return float(f1), float(f2)


def initial_guess(records, dt, band=(20.0, 600.0), zeta_default=0.05):
    """Decoupled (diagonal) M0, C0, K0 from peak picking and half-power damping on
    the FRF of each direction's impact; returns (M0, C0, K0, info)."""
    m, c, k, info = np.zeros(2), np.zeros(2), np.zeros(2), {}
    for d, name in ((0, "x"), (1, "y")):
        recs = [r for r in records if r.direction == d]
        if not recs:
            raise IdentificationError(f"no {'vertical' if d == 0 else 'horizontal'} impact among the "
                                      "records: the 2-DOF model needs both directions")
        r = max(recs, key=lambda r: np.sum(r.force[:, d] ** 2))
        n = r.force.shape[0]
        nfft = int(2 ** math.ceil(math.log2(max(16 * n, 4096))))
        F = np.fft.rfft(r.force[:, d], nfft)
        Yf = np.fft.rfft(r.response[:, d], nfft)
        freqs = np.fft.rfftfreq(nfft, dt)
        sel = (freqs >= band[0]) & (freqs <= min(band[1], 0.45 / dt))
        if np.max(np.abs(F[sel])) <= 0:
            raise IdentificationError(f"the {name} impact has no force in {band[0]}-{band[1]} Hz")
        H = np.zeros(len(freqs))
        H[sel] = np.abs(Yf[sel]) / np.maximum(np.abs(F[sel]), 1e-300)
        i_pk = int(np.argmax(H))
        fn = float(freqs[i_pk])
        hp = _half_power(freqs, H, i_pk)
        zeta = (hp[1] - hp[0]) / (2 * fn) if hp is not None else zeta_default
        zeta = float(min(max(zeta, 1e-3), 0.5))
        wn = 2 * math.pi * fn
        # |H| at resonance = 1 / (2 zeta k)  (one-DOF receptance, fn ~ wn for small zeta)
        k[d] = 1.0 / (2 * zeta * H[i_pk])
        m[d] = k[d] / wn ** 2
        c[d] = 2 * zeta * m[d] * wn
        info[name] = {"freq_hz": fn, "zeta": zeta, "k": float(k[d]), "m": float(m[d])}
    return np.diag(m), np.diag(c), np.diag(k), info


# -- prediction error fit ------------------------------------------------------------

@dataclass
class GreyBoxResult:
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    eigenvalues: np.ndarray
    freq_hz: np.ndarray
    zeta: np.ndarray
    whirl_ratio: np.ndarray
    whirl: list[str]
    fit_percent: list[list[float]]      # per record, [X, Y] (nan: channel without response)
    fit_quality: float                  # mean over records of the two-channel fit [%]
    iterations: int                     # Jacobian evaluations (Gauss-Newton iterations)
    nfev: int
    converged: bool
    message: str
    initial: dict
    omega: float = 0.0
    seconds: float = 0.0
    simulated: list[np.ndarray] = field(default_factory=list)
    initial_states: list = field(default_factory=list)   # fitted z0 = [q, q'] per record

    def table(self) -> list[dict]:
        return [{"mode": i + 1, "freq_hz": float(f), "zeta": float(z), "whirl": w,
                 "whirl_ratio": float(r)}
                for i, (f, z, w, r) in enumerate(zip(self.freq_hz, self.zeta, self.whirl,
                                                     self.whirl_ratio))]


class _Param:
    """Scaled parameter vector <-> (M, C, K)."""

    def __init__(self, m0: float, w0: float, symmetric_mass: bool):
        self.m0, self.w0, self.sym = m0, w0, symmetric_mass

    def unpack(self, x):
        L = np.array([[math.exp(x[0]), 0.0], [x[1], math.exp(x[2])]])
        i = 3
        s = 0.0
        if not self.sym:
            s, i = x[3], 4
        M = self.m0 * (L @ L.T + s * _J)
        C = self.m0 * self.w0 * x[i:i + 4].reshape(2, 2)
        K = self.m0 * self.w0 ** 2 * x[i + 4:i + 8].reshape(2, 2)
        return M, C, K

    def pack(self, M, C, K):
        Ms = 0.5 * (M + M.T) / self.m0
        L = np.linalg.cholesky(Ms)
        x = [math.log(L[0, 0]), L[1, 0], math.log(L[1, 1])]
        if not self.sym:
            x.append(0.5 * (M[0, 1] - M[1, 0]) / self.m0)
        x += list((C / (self.m0 * self.w0)).ravel()) + list((K / (self.m0 * self.w0 ** 2)).ravel())
        return np.array(x)


def identify(records, dt: float, omega: float = 0.0, *, tol: float = 0.01, max_iter: int = 200,
             symmetric_mass: bool = False, band=(20.0, 600.0), initial=None,
             whirl_tol: float = 1e-3, estimate_initial_state: bool = True) -> GreyBoxResult:
    """Fit the 2-DOF model to the impact ``records`` (list of :class:`ImpactRecord`,
    at least one vertical and one horizontal impact) sampled at ``dt`` [s], at
    spin speed ``omega`` [rad/s] (used only to label the whirl). ``initial``:
    optional (M0, C0, K0) instead of the peak-picking guess.
    ``estimate_initial_state``: fit each record's initial state too (as MATLAB
    ``pem``'s default), so residual vibration of an earlier impact or a record cut
    late does not bias the fit; False: from rest."""
    t0 = time.perf_counter()
    records = list(records or [])
    if not records:
        raise IdentificationError("no impact records")
    if not (math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"sample time must be positive, got {dt}")
    if not (math.isfinite(omega) and abs(omega) <= 1e6):
        raise IdentificationError(f"spin speed must be finite (|omega| <= 1e6 rad/s), got {omega}")
    if not 0 < tol < 1:
        raise IdentificationError(f"tolerance must lie in (0, 1), got {tol}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or not 1 <= max_iter <= 10_000:
        raise IdentificationError(f"max_iter must be an integer in [1, 10000], got {max_iter!r}")
    lo, hi = band
    if not (0 < lo < hi and math.isfinite(hi)):
        raise IdentificationError(f"band must be (low, high) Hz with 0 < low < high, got {band}")
    for r in records:
        if not np.any(r.force):
            raise IdentificationError(f"record {r.label!r} has no force (no impact)")
        if not np.any(r.response):
            raise IdentificationError(f"record {r.label!r} has no response")
    if initial is None:
        M0, C0, K0, info = initial_guess(records, dt, band)
    else:
        M0, C0, K0 = (np.asarray(a, float) for a in initial)
        info = {}
    m0 = float(np.mean(np.diag(M0)))
    w0 = float(math.sqrt(np.mean(np.diag(K0)) / m0))
    par = _Param(m0, w0, symmetric_mass)
    x0 = par.pack(M0, C0, K0)
    with np.errstate(over="ignore"):
        rms = [float(np.sqrt(np.mean(r.response ** 2))) for r in records]
    for r, v in zip(rms, records):
        if not math.isfinite(r):
            raise IdentificationError(f"record {v.label!r} is not usable: its RMS response overflows "
                                      f"(|y| up to {np.abs(v.response).max():.3g} m)")
    scales = [max(v, 1e-300) for v in rms]

    def predict(x):
        """Model outputs of all records at parameters x, and their initial states."""
        M, C, K = par.unpack(x)
        out, z0s = [], []
        for r in records:
            yhat, basis = _simulate(M, C, K, r.force, dt, estimate_initial_state)
            z0 = None
            if basis is not None:
                # the initial state enters linearly: solved exactly for each record at
                # each parameter vector (variable projection)
                Phi = basis.reshape(-1, 4)
                z0, *_ = np.linalg.lstsq(Phi, (r.response - yhat).ravel(), rcond=None)
                yhat = yhat + (Phi @ z0).reshape(yhat.shape)
            out.append(yhat)
            z0s.append(z0)
        return out, z0s

    def residual(x):
        with np.errstate(all="ignore"):
            try:
                yhats, _ = predict(x)
            except (np.linalg.LinAlgError, ValueError):
                return np.full(n_res, 1e6)
        e = np.concatenate([((yh - r.response) / s).ravel() for yh, r, s in zip(yhats, records, scales)])
        if not np.all(np.isfinite(e)):
            return np.full(e.shape, 1e6)
        return e

    n_res = sum(r.response.size for r in records)

    sol = least_squares(residual, x0, method="trf", xtol=tol, ftol=tol ** 2, gtol=1e-12,
                        max_nfev=max_iter * (len(x0) + 1))
    M, C, K = par.unpack(sol.x)
    lam, fn, zeta, ratio, labels = modes(M, C, K, omega, whirl_tol)
    sims, z0s = predict(sol.x)
    fits, overall = [], []
    for r, yhat in zip(records, sims):
        # a channel without response (the cross channel at standstill of a decoupled
        # rotor) has no meaningful normalised fit: nan when it carries < 1e-4 of the
        # record's energy (1 % in amplitude)
        energy = np.sum((r.response - r.response.mean(axis=0)) ** 2, axis=0)
        fits.append([nrmse_fit(r.response[:, i], yhat[:, i]) if energy[i] >= 1e-4 * energy.max()
                     else float("nan") for i in range(2)])
        # the record's fit over both channels together (the summary figure)
        overall.append(nrmse_fit((r.response - r.response.mean(axis=0)).ravel(),
                                 (yhat - r.response.mean(axis=0)).ravel()))
    quality = float(np.mean(overall))
    if not (math.isfinite(quality) and np.all(np.isfinite(lam)) and np.all(np.isfinite(M))
            and np.all(np.isfinite(C)) and np.all(np.isfinite(K))):
        raise IdentificationError(f"the fit is not usable: fit quality {quality} %, eigenvalues "
                                  f"{np.round(lam, 1).tolist()} (non-finite; a record is not a response "
                                  "to its force)")
    return GreyBoxResult(
        M=M, C=C, K=K, eigenvalues=lam, freq_hz=fn, zeta=zeta, whirl_ratio=ratio, whirl=labels,
        fit_percent=fits, fit_quality=quality,
        iterations=int(sol.njev or 0), nfev=int(sol.nfev), converged=bool(sol.status > 0),
        message=str(sol.message), initial={"M": M0, "C": C0, "K": K0, "modes": info},
        omega=float(omega), seconds=time.perf_counter() - t0, simulated=sims,
        initial_states=[None if z is None else np.asarray(z) for z in z0s])

"""Discrete state feedback with integral action and observer (J4 eqs. 21-29).

Design (once, at the design speed, J4: 8,000 rpm; applied at all speeds):

* plant: the reduced, ZOH-discretised design model x(k+1) = F x(k) + G u(k),
  y(k) = C x(k) of :mod:`agb_controller.design_model` (8 states
  [η1..η4, η̇1..η̇4], SI: η in m, η̇ in m/s);
* integral of the output error (J4 eq. 23, read with the accumulator that
  eq. 27's second block row [-C, I, 0] implies):
  zi(k+1) = zi(k) + r - C x(k)  (agb: e = r - y, so zi(k+1) = zi(k) + e(k));
* augmented plant [x; zi](k+1) = [[F, 0], [-C, I]] [x; zi] + [G; 0] u,
  gain from ``control.dlqr`` with Q = R1 / s² and R = R2 (eqs. 28-29),
  ``Ka = [K, -Ki]`` so that u = -Ka [x; zi] = -K x + Ki zi (eq. 25/29: the
  sign of the printed law, consistent with e = r - y);
* R1's ordering (reading of the mangled eq. 28): R1 = diag(3900, 2500,
  0 x 6, 25, 25) on [η1, η2, η3, η4, η̇1..η̇4, zi_x, zi_y]: the first two
  entries weigh the displacements of the first two modes (backward and
  forward: "a more damped response of the first two critical speeds"), the
  last two the integrals ("less important, smaller values");
* the scale s (``lqr.state_unit``, m): J4 gives R1 as bare numbers and does
  not say in what units its states were. On SI states (s = 1 m) the weights
  3900 m⁻² against 1 V⁻² are negligible (the regulator leaves the poles
  where they are). agb reads the weights on states in units of s = 0.1 mm
  (config/controller.yaml explains the choice);
* observer (eq. 24, predictor form): x̂(k+1) = F x̂ + G u + L (y - C x̂),
  L by pole placement (``scipy.signal.place_poles`` on (Fᵀ, Cᵀ), method KNV0:
  ``OBSERVER_METHOD``) at J4's
  z-plane poles [0.304 0.303 0.305 0.306 0.31 0.33 0.34 0.35] raised to
  ``lqr.observer_speed`` (s-plane scaling: z = p**a). agb uses a = 0.3
  (z = 0.70 ... 0.73): with J4's poles as printed (a = 1, ~950 Hz observer
  bandwidth) the reduced observer destabilises the full model at every speed
  (calibrated rig, 148 states with the housing: +635 ... +962 1/s at
  950-1,170 Hz; rigid housing: +70 ... +86 1/s at 2.4 kHz; controller.yaml).

:class:`StateFeedbackController` runs the law with the PID classes'
interface: ``update(e) -> u``, ``reset()``, ``saturated``, output clamp
±limit, and the same protection of the state (``rejected``, ``resets``,
``last_fault``; see pid.py). The LQR's u(k) does not use e(k), so a
rejected error still gets its command; the observer then predicts without
correction and the integral holds. The observer needs u and y: it keeps the last APPLIED (clamped) u,
and rebuilds y = r - e from the reference it was given (controller.yaml
``reference``, the same one controller_node subtracts).
"""
from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass

import numpy as np

from agb_common.params import Params, load
from agb_controller.design_model import DesignModel, design_model
from agb_controller.pid import StateGuard, _sign

__all__ = ["LQRDesign", "design_lqr", "design_from_params", "StateFeedbackController",
           "augmented", "closed_loop_matrix", "full_closed_loop_matrix", "discrete_to_continuous",
           "full_model_stability",
           "J4_R1", "J4_OBSERVER_POLES"]

#: J4 eq. 28 diagonal and the observer poles of sec. 3.1.2
J4_R1 = (3900.0, 2500.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 25.0, 25.0)
J4_OBSERVER_POLES = (0.304, 0.303, 0.305, 0.306, 0.31, 0.33, 0.34, 0.35)


@dataclass
class LQRDesign:
    dm: DesignModel
    K: np.ndarray          # (2, n) V/m, V s/m on the reduced states
    Ki: np.ndarray         # (2, 2) V/m (per sample of accumulated error)
    L: np.ndarray          # (n, 2) observer gain
    Q: np.ndarray          # weights actually used (SI states)
    R: np.ndarray
    S: np.ndarray          # Riccati solution
    reg_poles: np.ndarray  # eigenvalues of the augmented regulator (z-plane)
    obs_poles: np.ndarray  # eigenvalues of F - L C (z-plane)
    state_unit: float
    observer_speed: float = 1.0


def augmented(F, G, C):
    """(Fa, Ga) of the plant augmented with the error integrals."""
    n, m = F.shape[0], G.shape[1]
    p = C.shape[0]
    Fa = np.block([[F, np.zeros((n, p))], [-C, np.eye(p)]])
    Ga = np.vstack([G, np.zeros((p, m))])
    return Fa, Ga


def _gains_cache_path(arrays) -> object:
    """Disk-cache file of the gains for these exact input arrays (and library versions), or
    None when the cache folder is not writable (``bearing.table.cache_dir``: $AGB_CACHE_DIR,
    else ~/.cache/agb)."""
    import hashlib
    from importlib.metadata import version

    from agb_plant_sim.bearing.table import cache_dir
    h = hashlib.sha256(f"lqr-gains-2|{OBSERVER_METHOD}|{version('control')}|{version('scipy')}|{np.__version__}"
                       .encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    d = cache_dir()
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d / f"lqr_gains_{h.hexdigest()[:20]}.npz"


#: ``scipy.signal.place_poles`` method of the observer gain. With two outputs the gain
#: placing the poles is not unique; both methods pick one by an iteration that does not
#: converge for J4's nearly coincident poles (z = 0.70 ... 0.73). YT's (scipy's default)
#: pick moved with round-off: the L of the same design differed by 5.8 % between 1 and 2
#: OpenBLAS threads (up to 29 % with more iterations), and the lqr run-up's peak with it
#: (3.74 vs 3.88 um). KNV0's pick is the same L to 1e-5 relative after 30, 300 or 3,000
#: iterations and with either thread count; it places the poles to 3.4e-6 (checked in
#: design_lqr) against YT's 1e-7.
OBSERVER_METHOD = "KNV0"


def _lqr_and_observer_gains(Fa, Ga, Q, R2, F, C, poles):
    """(Ka, S, E) of ``control.dlqr(Fa, Ga, Q, R2)`` and the observer gain of
    ``scipy.signal.place_poles(F.T, C.T, poles, method=OBSERVER_METHOD)``, from a disk cache keyed on the exact
    input bytes: a warm start of the main job imports neither python-control nor
    scipy.signal (about 2 s) and skips both solves; the cached arrays are those the
    solves gave for these inputs, so the design is bit-identical."""
    path = _gains_cache_path((Fa, Ga, Q, R2, F, C, poles))
    if path is not None and path.is_file():
        try:
            with np.load(path) as z:
                return z["Ka"], z["S"], z["E"], z["L"]
        except (OSError, ValueError, KeyError):
            pass                                     # unreadable: recompute and rewrite
    import control
    from scipy.signal import place_poles

    Ka, S, E = control.dlqr(Fa, Ga, Q, R2)
    with warnings.catch_warnings():
        # the robustness iteration stops at maxiter ("convergence was not reached"):
        # the poles are still placed; checked by design_lqr (OBSERVER_METHOD)
        warnings.simplefilter("ignore", UserWarning)
        L = place_poles(F.T, C.T, poles, method=OBSERVER_METHOD).gain_matrix.T
    Ka, S, E, L = (np.asarray(a) for a in (Ka, S, E, L))
    if path is not None:
        import os
        import tempfile
        try:
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
            with os.fdopen(fd, "wb") as f:
                np.savez(f, Ka=Ka, S=S, E=E, L=L)
            os.replace(tmp, path)
        except OSError:
            pass                                     # read-only cache: the design still stands
    return Ka, S, E, L


def design_lqr(dm: DesignModel, R1=J4_R1, R2=(1.0, 1.0), observer_poles=J4_OBSERVER_POLES,
               state_unit: float = 1e-4, observer_speed: float = 1.0) -> LQRDesign:
    n = dm.F.shape[0]
    R1 = np.asarray(R1, float)
    R1 = np.diag(R1) if R1.ndim == 1 else R1
    R2 = np.asarray(R2, float)
    R2 = np.diag(R2) if R2.ndim == 1 else R2
    if R1.shape != (n + 2, n + 2):
        raise ValueError(f"R1 must be {n + 2}x{n + 2} for {n} reduced states, got {R1.shape}")
    if R2.shape != (2, 2):
        raise ValueError(f"R2 must be 2x2, got {R2.shape}")
    poles = np.asarray(observer_poles, complex if np.iscomplexobj(observer_poles) else float)
    if poles.shape != (n,) or np.any(np.abs(poles) >= 1) or np.any(np.abs(poles) <= 0):
        raise ValueError(f"need {n} observer poles inside the unit circle, got {list(observer_poles)}")
    if not observer_speed > 0:
        raise ValueError(f"observer_speed must be > 0, got {observer_speed}")
    # s-plane scaling of the poles: s -> observer_speed * s, i.e. z -> z**observer_speed
    poles = poles ** observer_speed
    Fa, Ga = augmented(dm.F, dm.G, dm.Cr)
    Q = R1 / state_unit ** 2
    Ka, S, E, L = _lqr_and_observer_gains(Fa, Ga, Q, R2, dm.F, dm.Cr, poles)
    K, Ki = Ka[:, :n], -Ka[:, n:]
    placed = np.sort_complex(np.linalg.eigvals(dm.F - L @ dm.Cr))
    if np.max(np.abs(placed - np.sort_complex(poles.astype(complex)))) > 1e-3:
        raise RuntimeError(f"observer pole placement failed: wanted {poles}, got {placed}")
    return LQRDesign(dm, K, Ki, L, Q, R2, np.asarray(S), np.asarray(E),
                     np.linalg.eigvals(dm.F - L @ dm.Cr), state_unit, observer_speed)


_DESIGNS: dict[str, LQRDesign] = {}


def design_from_params(p: Params | None = None) -> LQRDesign:
    """The design of ``controller.yaml`` (``lqr`` section, ``sample_time``),
    memoised in-process on the parameter digests (about 0.4 s the first time,
    mostly the cached bearing table and one 144x144 eigen-decomposition)."""
    p = p if p is not None else load("controller")
    s = p.section("lqr")
    ts = p.float("sample_time", positive=True)
    ov = s.get_any("plant_overrides", []) or []
    if not isinstance(ov, list) or not all(isinstance(x, str) for x in ov):
        from agb_common.params import ParamError
        raise ParamError(p.source, "lqr.plant_overrides", f"expected a list of KEY=VALUE strings, got {ov!r}")
    plant = load("agb_plant_sim:plant", ov)
    from agb_plant_sim.calibration import calibration_digest
    key = "|".join([s.digest(), plant.digest(), repr(ts), calibration_digest()])
    if key not in _DESIGNS:
        n_modes = s.int("n_states", lo=2) // 2
        if 2 * n_modes != s.int("n_states"):
            from agb_common.params import ParamError
            raise ParamError(p.source, "lqr.n_states", "must be even (complex pairs)")
        dm = design_model(s.float("design_speed_rpm", nonnegative=True), ts, n_modes, plant)
        _DESIGNS[key] = design_lqr(dm, s.floats("r1", 2 * n_modes + 2), s.floats("r2", 2),
                                   s.floats("observer_poles", 2 * n_modes),
                                   state_unit=s.float("state_unit", positive=True),
                                   observer_speed=s.float("observer_speed", 1.0, positive=True))
    return _DESIGNS[key]


def closed_loop_matrix(d: LQRDesign):
    """J4 eq. 27 on the reduced model: h = [x, zi, x - x̂] (r = 0)."""
    F, G, C = d.dm.F, d.dm.G, d.dm.Cr
    n = F.shape[0]
    Z = np.zeros
    return np.block([[F - G @ d.K, G @ d.Ki, G @ d.K],
                     [-C, np.eye(2), Z((2, n))],
                     [Z((n, n)), Z((n, 2)), F - d.L @ C]])


def full_closed_loop_matrix(d: LQRDesign, Fd, Gd, Cd):
    """Any discrete plant (Fd, Gd, Cd) (e.g. the full 144-state model at
    another speed) with the reduced observer and integral: states
    [z, zi, x̂] (no saturation)."""
    F, G, C = d.dm.F, d.dm.G, d.dm.Cr
    n = F.shape[0]
    Z = np.zeros
    return np.block([[Fd, Gd @ d.Ki, -Gd @ d.K],
                     [-Cd, np.eye(2), Z((2, n))],
                     [d.L @ Cd, G @ d.Ki, F - G @ d.K - d.L @ C]])


def full_model_stability(d: LQRDesign, rpms, plant_params: Params | None = None,
                         pid: dict | None = None) -> list[dict]:
    """Closed loop of the reduced-observer controller on the FULL discretised
    model at each speed. Returns per speed the largest |z| and Re s among the
    closed-loop poles that are not untouched open-loop poles (the FE model
    has undamped modes, |z| = 1 to round-off, that the loop cannot move:
    poles equal to an open-loop one within 1e-9 are set aside), and the same
    for the PID of ``pid`` (kp, ki, kd, cutoff_hz) when given."""
    from agb_controller.design_model import full_model, zoh
    from agb_controller.root_locus import pid_discrete_matrix

    ts = d.dm.ts
    out = []
    for rpm in rpms:
        fm = full_model(float(rpm), plant_params)
        Fd, Gd = zoh(fm.A, fm.B, ts)
        ol = np.linalg.eigvals(Fd)
        row = {"rpm": float(rpm), "open_loop_max_abs_z": float(np.abs(ol).max())}
        mats = {"lqr": full_closed_loop_matrix(d, Fd, Gd, fm.C)}
        if pid is not None:
            mats["pid"] = pid_discrete_matrix(Fd, Gd, fm.C, pid["kp"], pid["ki"], pid["kd"],
                                              pid["cutoff_hz"], ts)
        for name, M in mats.items():
            cl = np.linalg.eigvals(M)
            moved = np.array([np.abs(ol - z).min() > 1e-9 for z in cl])
            zc = cl[moved]
            s = discrete_to_continuous(zc, ts)
            i = int(np.argmax(np.abs(zc)))
            # the same mode open loop: the open-loop pole nearest the least damped one
            near = ol[np.argmin(np.abs(ol - zc[i]))]
            row[name] = {"max_abs_z": float(np.abs(zc).max()), "max_re_s": float(s.real.max()),
                         "worst_hz": float(abs(s[i].imag) / (2 * math.pi)),
                         "worst_open_loop_re_s": float(discrete_to_continuous(near, ts).real),
                         "stable": bool(np.abs(zc).max() < 1.0),
                         "untouched_poles": int((~moved).sum())}
        out.append(row)
    return out


def discrete_to_continuous(zs, ts: float) -> np.ndarray:
    """s = ln(z)/Ts (principal branch)."""
    return np.log(np.asarray(zs, complex)) / ts


class StateFeedbackController(StateGuard):
    """u = -K x̂ + Ki zi with the predictor observer (J4 eqs. 23-25).

    ``update(e)``, e = r - y [m]: returns the clamped command u(k) computed
    from x̂(k), zi(k) (which use measurements up to k-1, as eq. 24), then
    advances x̂ with the applied u(k) and y(k) = r - e(k), and zi with e(k).
    Anti-windup: the integral is held while a saturated channel's integral
    action would deepen the saturation (as the PID's conditional
    integration); the observer always sees the applied (clamped) u.
    """

    def __init__(self, design: LQRDesign, reference=(0.0, 0.0), ts: float | None = None,
                 limit: float = 5.0, measurement_range: float = sys.float_info.max):
        self.d = design
        self._init_guard(measurement_range)
        self.ts = design.dm.ts if ts is None else ts
        if not math.isclose(self.ts, design.dm.ts, rel_tol=1e-12):
            raise ValueError(f"design sample time {design.dm.ts} differs from {self.ts}")
        self.limit = limit
        self.r = np.asarray(reference, float).reshape(2)
        self.F, self.G, self.C = design.dm.F, design.dm.G, design.dm.Cr
        self.K, self.Ki, self.L = design.K, design.Ki, design.L
        self.reset()

    def reset(self):
        n = self.F.shape[0]
        # the update's operand [x̂ (n), zi (2), u (2), y (2)], two buffers taken in turn
        self._w, self._w_next = np.zeros(n + 6), np.zeros(n + 6)
        self._ops_of = None
        self._u = (0.0, 0.0)
        self._sat = (False, False)

    # state as views of the operand (the scheduled controller and bumpless assign them)
    @property
    def xh(self) -> np.ndarray:
        """Observer state x̂ (n,) (a view, advanced in place)."""
        return self._w[:self.F.shape[0]]

    @xh.setter
    def xh(self, value) -> None:
        self._w[:self.F.shape[0]] = value

    @property
    def zi(self) -> np.ndarray:
        """Error integral (2,) (a view)."""
        n = self.F.shape[0]
        return self._w[n:n + 2]

    @zi.setter
    def zi(self, value) -> None:
        n = self.F.shape[0]
        self._w[n:n + 2] = value

    @property
    def u(self) -> np.ndarray:
        """Last applied (clamped) command [V]."""
        return np.array(self._u)

    @u.setter
    def u(self, value) -> None:
        a, b = np.asarray(value, float).reshape(2).tolist()
        self._u = (a, b)

    @property
    def saturated(self) -> np.ndarray:
        return np.array(self._sat)

    @saturated.setter
    def saturated(self, value) -> None:
        a, b = np.asarray(value, bool).reshape(2).tolist()
        self._sat = (a, b)

    @property
    def out(self) -> np.ndarray:
        return self.u

    def _operators(self) -> tuple:
        """``[-K, Ki, 0, 0]`` and ``[F - L C, 0, G, L]`` on the operand, the reference and
        Ki as floats; rebuilt when a matrix is replaced (the scheduled controller)."""
        o = self._ops_of
        if o is None or o[0][0] is not self.F or o[0][1] is not self.G or o[0][2] is not self.C \
                or o[0][3] is not self.K or o[0][4] is not self.Ki or o[0][5] is not self.L:
            src = F, G, C, K, Ki, L = self.F, self.G, self.C, self.K, self.Ki, self.L
            n = F.shape[0]
            Mu = np.hstack([-K, Ki, np.zeros((2, 4))])
            Mo = np.hstack([F - L @ C, np.zeros((n, 2)), G, L])
            o = self._ops_of = (src, Mu, Mo, self.r.tolist(), Ki.tolist())
        return o

    def bumpless(self, u_prev, e=None) -> None:
        """Start from the command ``u_prev`` of the controller this one replaces
        (bumpless mode switch): x̂ the least-norm state with C x̂ = y (y = r - e;
        0 without a valid ``e``) and the error integral set so that the first
        command -K x̂ + Ki zi is ``u_prev`` (clamped to the output limit)."""
        u0 = np.clip(np.asarray(u_prev, float).reshape(2), -self.limit, self.limit)
        self.reset()
        if not np.all(np.isfinite(u0)):
            return
        if e is not None and np.all(np.isfinite(e)) and np.all(np.abs(e) <= self.measurement_range):
            self.xh = np.linalg.pinv(self.C) @ (self.r - np.asarray(e, float).reshape(2))
        self.zi = np.linalg.lstsq(self.Ki, u0 + self.K @ self.xh, rcond=None)[0]
        self.u = u0

    def update(self, e) -> np.ndarray:
        """Command (ux, uy) [V] for the error ``e`` = r - y (2 values, m)."""
        ex, ey = e.tolist() if type(e) is np.ndarray else e
        return np.array(self.update2(ex, ey))

    def update2(self, ex: float, ey: float) -> tuple[float, float]:
        """Command (ux, uy) [V] for the error (ex, ey) [m], on floats: u(k) = [-K, Ki] [x̂; zi]
        and x̂(k+1) = (F - L C) x̂ + G u + L y, one product each on the preallocated operand
        (the former code's F x̂ + G u + L (y - C x̂) regrouped: equal to round-off)."""
        _, Mu, Mo, (r0, r1), ((k00, k01), (k10, k11)) = self._operators()
        w, nxt = self._w, self._w_next
        n = self.F.shape[0]
        raw0, raw1 = np.dot(Mu, w).tolist()              # u(k) does not use e(k)
        if not self._finite2(raw0, raw1):
            return self._u
        lim = self.limit
        s0, s1 = abs(raw0) > lim, abs(raw1) > lim
        u0, u1 = min(max(raw0, -lim), lim), min(max(raw1, -lim), lim)
        self._sat, self._u = (s0, s1), (u0, u1)
        w[n + 2] = u0
        w[n + 3] = u1
        if self._bad2(ex, ey):
            # a missing measurement: the observer predicts without correction, the
            # integral holds
            nxt[:n] = self.F @ w[:n] + self.G @ w[n + 2:n + 4]
            nxt[n:n + 2] = w[n:n + 2]
        else:
            w[n + 4] = r0 - ex
            w[n + 5] = r1 - ey
            np.dot(Mo, w, out=nxt[:n])
            deeper = (s0 and _sign(k00 * ex + k01 * ey) == _sign(raw0)) or \
                     (s1 and _sign(k10 * ex + k11 * ey) == _sign(raw1))
            if deeper:
                nxt[n:n + 2] = w[n:n + 2]
            else:
                nxt[n] = w[n] + ex
                nxt[n + 1] = w[n + 1] + ey
        self._w, self._w_next = nxt, w
        return self._u

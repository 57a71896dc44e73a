"""Discrete P and PID controllers of the active gas bearing (J3, J4 eq. 20).

Two decoupled channels (X → ux, Y → uy). Discretisation at Ts:

* P:   u_k = LP(Kp e_k), LP a first-order low-pass (cut-off N Hz) discretised
       by backward Euler: v_k = (v_{k-1} + a Kp e_k)/(1 + a), a = 2πN Ts.
* PID: u_k = Kp e_k + I_k + D_k with I_k = I_{k-1} + Ki Ts e_k (frozen while
       the output saturates in the direction that would deepen saturation:
       conditional-integration anti-windup) and the filtered derivative
       D_k = (D_{k-1} + Kd ωf (e_k - e_{k-1}))/(1 + ωf Ts), ωf = 2πN.

Errors are e = r - y (see ``config/controller.yaml`` for the sign
convention and how the J3 and J4 gains map onto it). Outputs are clamped to
±limit; ``saturated`` tells which channel was clamped.

Bad input never reaches the state (every controller, also the LQR):

* an error that is non-finite or larger than ``measurement_range`` (a
  sensor fault: no physical disc motion is that large) is rejected: the
  state is not advanced, the previous output is returned (the LQR: see
  lqr.py), ``rejected`` counts it and ``last_fault`` says why;
* if the output computed from a finite state is ever non-finite anyway, the
  state is reset to zero, the output is 0, ``resets`` counts it.

The checks are plain float comparisons on ``tolist()`` values (no numpy ufunc).

Hot path on floats (issue 10): ``update2(ex, ey) -> (ux, uy)`` runs the law on Python
floats, the same operations in the same order as the former 2-element numpy code, so
the results are bit-identical; ``update(e)`` wraps it (array in, array out). The
state (``v``, ``i``, ``d``) is a list of two floats, ``out`` and ``saturated`` are
built from the last floats when read.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from agb_common.params import Params, load

__all__ = ["PController", "PIDController", "StateGuard", "build_controller", "MODES"]

MODES = ("off", "p", "pid", "lqr", "pid_retuned", "lqr_scheduled")


class StateGuard:
    """Keeps bad input out of a controller's state (see the module doc). The
    controller has ``measurement_range``, ``out`` (last output), ``reset()``."""

    def _init_guard(self, measurement_range: float) -> None:
        self.measurement_range = measurement_range
        self.rejected = 0          # errors refused (non-finite or beyond measurement_range)
        self.resets = 0            # state resets after a non-finite output
        self.last_fault = ""

    def _bad(self, e) -> bool:
        """True (and counted) if the error ``e`` (2 values, m) must not reach the state."""
        # Python floats: unpacking a numpy array makes numpy scalars, ~5x slower to compare
        ex, ey = e.tolist() if type(e) is np.ndarray else e
        return self._bad2(ex, ey)

    def _bad2(self, ex: float, ey: float) -> bool:
        """:meth:`_bad` on the two components."""
        r = self.measurement_range
        if -r <= ex <= r and -r <= ey <= r:          # False for nan
            return False
        self.rejected += 1
        self.last_fault = (f"rejected error ({ex}, {ey}) m: non-finite or beyond the "
                           f"measurement range {r} m ({self.rejected} so far)")
        return True

    def _finite(self, u) -> bool:
        """False (state reset, counted) if the unclamped output ``u`` is not finite."""
        a, b = u.tolist()
        return self._finite2(a, b)

    def _finite2(self, a: float, b: float) -> bool:
        """:meth:`_finite` on the two components."""
        if math.isfinite(a + b):
            return True
        self.resets += 1
        self.last_fault = f"non-finite output {[a, b]}: state reset"
        self.reset()
        return False


def _sign(x: float) -> int:
    """np.sign on a finite float (-0.0 -> 0)."""
    return (x > 0.0) - (x < 0.0)


class _Base(StateGuard):
    def __init__(self, ts: float, limit: float, measurement_range: float = sys.float_info.max):
        self.ts, self.limit = ts, limit
        self._init_guard(measurement_range)
        self._sat = (False, False)
        self._u = (0.0, 0.0)       # last output (held while inputs are rejected)

    @property
    def out(self) -> np.ndarray:
        """Last (clamped) output (ux, uy) [V]."""
        return np.array(self._u)

    @property
    def saturated(self) -> np.ndarray:
        """Channels whose unclamped output exceeded the limit at the last update."""
        return np.array(self._sat)

    def update(self, e) -> np.ndarray:
        """Command (ux, uy) [V] for the error ``e`` = r - y (2 values, m)."""
        ex, ey = e.tolist() if type(e) is np.ndarray else e
        return np.array(self.update2(ex, ey))

    def _clamp2(self, a: float, b: float) -> tuple[float, float]:
        lim = self.limit
        self._sat = (abs(a) > lim, abs(b) > lim)
        self._u = (min(max(a, -lim), lim), min(max(b, -lim), lim))
        return self._u


class PController(_Base):
    def __init__(self, kp, cutoff_hz: float, ts: float, limit: float, measurement_range: float = sys.float_info.max):
        super().__init__(ts, limit, measurement_range)
        self.kp = np.asarray(kp, float)
        self.a = 2 * math.pi * cutoff_hz * ts
        self._akp: tuple = (None, None)
        self.reset()

    def reset(self):
        self.v = [0.0, 0.0]
        self._u = (0.0, 0.0)

    def update2(self, ex: float, ey: float) -> tuple[float, float]:
        """Command (ux, uy) [V] for the error (ex, ey) = r - y [m], on floats."""
        if self._bad2(ex, ey):
            return self._u
        kp, akp = self._akp
        if kp is not self.kp:                         # a Kp per channel, grouped as the array form groups it
            self._akp = kp, akp = self.kp, (self.a * self.kp).tolist()
        a1 = 1 + self.a
        v0, v1 = self.v
        v0 = (v0 + akp[0] * ex) / a1
        v1 = (v1 + akp[1] * ey) / a1
        if not self._finite2(v0, v1):
            return self._u
        self.v = [v0, v1]
        return self._clamp2(v0, v1)


class PIDController(_Base):
    def __init__(self, kp, ki, kd, cutoff_hz: float, ts: float, limit: float,
                 measurement_range: float = sys.float_info.max):
        super().__init__(ts, limit, measurement_range)
        self.kp, self.ki, self.kd = (np.asarray(g, float) for g in (kp, ki, kd))
        self.wf = 2 * math.pi * cutoff_hz
        self._gain_floats: tuple | None = None
        self.reset()

    def _gains(self) -> tuple:
        """(kp, ki Ts, kd wf, ki, 1 + wf Ts) as floats per channel, grouped as the array
        form groups them; recomputed when a gain array is replaced (a runtime change)."""
        g = self._gain_floats
        if g is None or g[0] is not self.kp or g[1] is not self.ki or g[2] is not self.kd:
            g = self._gain_floats = (self.kp, self.ki, self.kd, self.kp.tolist(), (self.ki * self.ts).tolist(),
                                     (self.kd * self.wf).tolist(), self.ki.tolist(), 1 + self.wf * self.ts)
        return g

    def reset(self):
        self.i = [0.0, 0.0]
        self.d = [0.0, 0.0]
        self.e_prev = None
        self._u = (0.0, 0.0)

    def bumpless(self, u_prev, e=None) -> None:
        """Start from the command ``u_prev`` of the controller this one replaces
        (bumpless mode switch): derivative 0, e_prev = e, integral
        u_prev - Kp e, so the first command is u_prev if the error holds."""
        u0 = np.clip(np.asarray(u_prev, float).reshape(2), -self.limit, self.limit)
        self.reset()
        if not np.all(np.isfinite(u0)):
            return
        ok = e is not None and np.all(np.isfinite(e)) and np.all(np.abs(e) <= self.measurement_range)
        e = np.asarray(e, float).reshape(2) if ok else np.zeros(2)
        self.e_prev = tuple(e.tolist()) if ok else None
        self.i = (u0 - self.kp * e).tolist()
        self._u = tuple(u0.tolist())

    def update2(self, ex: float, ey: float) -> tuple[float, float]:
        """Command (ux, uy) [V] for the error (ex, ey) = r - y [m], on floats (the
        operations of the former array code, channel by channel: bit-identical)."""
        if self._bad2(ex, ey):
            return self._u
        _, _, _, kp, kits, kdwf, ki, den = self._gains()
        ep = self.e_prev
        if ep is None:
            de0 = de1 = 0.0
        else:
            de0, de1 = ex - ep[0], ey - ep[1]
        self.e_prev = (ex, ey)
        d0 = (self.d[0] + kdwf[0] * de0) / den
        d1 = (self.d[1] + kdwf[1] * de1) / den
        self.d = [d0, d1]
        i0, i1 = self.i
        n0, n1 = i0 + kits[0] * ex, i1 + kits[1] * ey
        u0, u1 = kp[0] * ex + n0 + d0, kp[1] * ey + n1 + d1
        # conditional integration: keep the old integral where the new one
        # would push an already saturated output further out
        lim = self.limit
        if not (abs(u0) > lim and _sign(u0) == _sign(ki[0] * ex)):
            i0 = n0
        if not (abs(u1) > lim and _sign(u1) == _sign(ki[1] * ey)):
            i1 = n1
        self.i = [i0, i1]
        u0, u1 = kp[0] * ex + i0 + d0, kp[1] * ey + i1 + d1
        if not self._finite2(u0, u1):
            return self._u
        return self._clamp2(u0, u1)


class _Off(_Base):
    def reset(self):
        pass

    def update2(self, ex: float, ey: float) -> tuple[float, float]:
        self._bad2(ex, ey)              # counted like the others; the output is 0 anyway
        self._sat = (False, False)
        return (0.0, 0.0)


def build_controller(mode: str, params: Params | None = None):
    """Controller for ``mode`` (one of ``MODES``) from ``controller.yaml``."""
    p = params if params is not None else load("controller")
    ts = p.float("sample_time", positive=True)
    lim = p.float("output_limit", positive=True)
    rng = p.float("measurement_range", positive=True)
    if mode == "off":
        return _Off(ts, lim, rng)
    if mode == "p":
        return PController(p.floats("p.kp", 2), p.float("p.cutoff", positive=True), ts, lim, rng)
    if mode in ("pid", "pid_retuned"):
        # "pid": J4 eq. 20 as printed; "pid_retuned": NOT the thesis' gains, tuned on the
        # calibrated model (controller.yaml explains how)
        return PIDController(p.floats(f"{mode}.kp", 2), p.floats(f"{mode}.ki", 2), p.floats(f"{mode}.kd", 2),
                             p.float(f"{mode}.derivative_cutoff", positive=True), ts, lim, rng)
    if mode == "lqr":
        from agb_controller.lqr import StateFeedbackController, design_from_params
        return StateFeedbackController(design_from_params(p), p.floats("reference", 2), ts, lim,
                                       measurement_range=rng)
    if mode == "lqr_scheduled":
        # gain-scheduled over the measured speed (set_speed), issue 14: scheduled_lqr.py
        from agb_controller.scheduled_lqr import ScheduledStateFeedbackController, schedule_from_params
        return ScheduledStateFeedbackController(schedule_from_params(p), p.floats("reference", 2), ts, lim,
                                                measurement_range=rng)
    raise ValueError(f"unknown controller mode {mode!r}; available: {', '.join(MODES)}")

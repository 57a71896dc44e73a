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
        if math.isfinite(a + b):
            return True
        self.resets += 1
        self.last_fault = f"non-finite output {list(u)}: state reset"
        self.reset()
        return False


class _Base(StateGuard):
    def __init__(self, ts: float, limit: float, measurement_range: float = sys.float_info.max):
        self.ts, self.limit = ts, limit
        self._init_guard(measurement_range)
        self.saturated = np.zeros(2, bool)
        self.out = np.zeros(2)     # last output (held while inputs are rejected)

    def _clamp(self, u: np.ndarray) -> np.ndarray:
        self.saturated = np.abs(u) > self.limit
        return np.clip(u, -self.limit, self.limit)


class PController(_Base):
    def __init__(self, kp, cutoff_hz: float, ts: float, limit: float, measurement_range: float = sys.float_info.max):
        super().__init__(ts, limit, measurement_range)
        self.kp = np.asarray(kp, float)
        self.a = 2 * math.pi * cutoff_hz * ts
        self.reset()

    def reset(self):
        self.v = np.zeros(2)
        self.out = np.zeros(2)

    def update(self, e) -> np.ndarray:
        if self._bad(e):
            return self.out
        v = (self.v + self.a * self.kp * np.asarray(e, float)) / (1 + self.a)
        if not self._finite(v):
            return self.out
        self.v = v
        self.out = self._clamp(v)
        return self.out


class PIDController(_Base):
    def __init__(self, kp, ki, kd, cutoff_hz: float, ts: float, limit: float,
                 measurement_range: float = sys.float_info.max):
        super().__init__(ts, limit, measurement_range)
        self.kp, self.ki, self.kd = (np.asarray(g, float) for g in (kp, ki, kd))
        self.wf = 2 * math.pi * cutoff_hz
        self.reset()

    def reset(self):
        self.i = np.zeros(2)
        self.d = np.zeros(2)
        self.e_prev = None
        self.out = np.zeros(2)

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
        self.e_prev = e if ok else None
        self.i = u0 - self.kp * e
        self.out = u0

    def update(self, e) -> np.ndarray:
        if self._bad(e):
            return self.out
        e = np.asarray(e, float)
        de = np.zeros(2) if self.e_prev is None else e - self.e_prev
        self.e_prev = e
        self.d = (self.d + self.kd * self.wf * de) / (1 + self.wf * self.ts)
        i_new = self.i + self.ki * self.ts * e
        u = self.kp * e + i_new + self.d
        # conditional integration: keep the old integral where the new one
        # would push an already saturated output further out
        deeper = (np.abs(u) > self.limit) & (np.sign(u) == np.sign(self.ki * e))
        self.i = np.where(deeper, self.i, i_new)
        u = self.kp * e + self.i + self.d
        if not self._finite(u):
            return self.out
        self.out = self._clamp(u)
        return self.out


class _Off(_Base):
    def reset(self):
        pass

    def update(self, e) -> np.ndarray:
        self._bad(e)                    # counted like the others; the output is 0 anyway
        self.saturated = np.zeros(2, bool)
        return np.zeros(2)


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

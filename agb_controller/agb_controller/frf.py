"""Closed-loop frequency response to a force on the disc (J3 Figs. 13-14,
thesis Fig. 4.4; J4 Fig. 6), with the P controller of J3 or the PID of J4.

Sampled-data loop at Ts, exactly as the simulation runs it: the full
144-state model (``design_model.full_model``) discretised with the zero-order
hold for both the valve voltages and the disc force, the discrete controller
u = C(z) e with e = -y (reference 0), and optionally the piezo valves'
small-signal dynamics V(z) (local PD loop around a stack of slope ``g``,
``piezo_valve.DiscretePD``) between the command and the film:

    Y(z) = (I + P_u(z) V(z) C(z))^-1 P_f(z) F(z).

Without valves (``valve_slope=None``) the actuator is the MRE bearing's
quasi-static B*, as in the design model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agb_common.params import Params, load
from agb_common.results import ResultMapping

__all__ = ["p_controller_tf", "pid_controller_tf", "lqr_controller_tf", "valve_tf", "closed_loop_frf",
           "ClosedLoopFRF"]


@dataclass(frozen=True, eq=False)
class ClosedLoopFRF(ResultMapping):
    """Disc force -> disc displacement FRF ``H`` (n, 2, 2) [m/N] at ``freqs_hz`` (n,)
    [Hz], at ``rpm``, with the model's ``Bstar`` (2x2) [N/V] and film ``K`` (2x2) [N/m]."""
    freqs_hz: np.ndarray
    H: np.ndarray
    rpm: float
    Bstar: np.ndarray
    K: np.ndarray


def p_controller_tf(z, kp, cutoff_hz: float, ts: float):
    """J3's P law with its first-order low-pass (backward Euler, as pid.PController)."""
    a = 2 * math.pi * cutoff_hz * ts
    return a * np.asarray(kp, float) / (1 + a - 1 / z)


def pid_controller_tf(z, kp, ki, kd, cutoff_hz: float, ts: float):
    """J4's PID as pid.PIDController: Kp + Ki Ts/(1 - z^-1) + filtered Kd."""
    wf = 2 * math.pi * cutoff_hz
    kp, ki, kd = (np.asarray(g, float) for g in (kp, ki, kd))
    return kp + ki * ts / (1 - 1 / z) + kd * wf * (1 - 1 / z) / (1 + wf * ts - 1 / z)


def lqr_controller_tf(z, design):
    """2x2 C(z) of the observer-based state feedback with integral action
    (lqr.StateFeedbackController, no saturation), such that u = C(z) e, e = -y:
    compensator states [x̂, zi] with x̂+ = (F - GK - LC) x̂ + G Ki zi + L y,
    zi+ = zi - y, u = -K x̂ + Ki zi."""
    F, G, C = design.dm.F, design.dm.G, design.dm.Cr
    n = F.shape[0]
    Ac = np.block([[F - G @ design.K - design.L @ C, G @ design.Ki],
                   [np.zeros((2, n)), np.eye(2)]])
    Bc = np.vstack([design.L, -np.eye(2)])
    Cc = np.hstack([-design.K, design.Ki])
    Ky = Cc @ np.linalg.solve(z * np.eye(n + 2) - Ac, Bc)
    return -Ky


def valve_tf(z, slope: float, valve_params: Params | None = None):
    """Small-signal response of one valve (command -> effective voltage seen by
    the film in the same plant step) around a stack of slope ``slope`` V/V."""
    from agb_plant_sim.piezo_valve import ValveParams
    vp = ValveParams.from_params(valve_params if valve_params is not None else load("agb_plant_sim:valve"))
    kp, kd, N, t = vp.kp, vp.kd, vp.derivative_filter, vp.sample_time
    g = float(slope)
    Av = np.array([[-g * (kp + N * kd), -g * N], [-t * N * kd, 1 - t * N]])
    ff = 1.0 if vp.reference_feedforward else 0.0
    bv = np.array([g * (ff + kp + N * kd), t * N * kd])
    return z * np.linalg.solve(z * np.eye(2) - Av, bv)[0]


def closed_loop_frf(rpm: float, freqs_hz, controller=None, plant_params: Params | None = None,
                    ts: float = 2e-4, valve_slope: float | None = None) -> ClosedLoopFRF:
    """Disc force -> disc displacement FRF (2x2 per frequency, m/N).

    ``controller(z)``: C(z) of u = C(z) e, as (2,) diagonal gains or a 2x2
    matrix (None: open loop)."""
    from agb_controller.design_model import full_model, zoh

    fm = full_model(rpm, plant_params)
    n = fm.A.shape[0]
    F, G = zoh(fm.A, np.hstack([fm.B, fm.E]), ts)
    H = np.empty((len(freqs_hz), 2, 2), complex)
    I = np.eye(n)
    for i, f in enumerate(np.asarray(freqs_hz, float)):
        z = np.exp(2j * math.pi * f * ts)
        X = np.linalg.solve(z * I - F, G)
        Pu, Pf = fm.C @ X[:, :2], fm.C @ X[:, 2:]
        if controller is None:
            H[i] = Pf
            continue
        Cz = np.asarray(controller(z))
        if Cz.shape != (2, 2):
            Cz = np.diag(np.broadcast_to(Cz, (2,)))
        if valve_slope is not None:
            Cz = valve_tf(z, valve_slope) * Cz
        H[i] = np.linalg.solve(np.eye(2) + Pu @ Cz, Pf)
    return ClosedLoopFRF(freqs_hz=np.asarray(freqs_hz, float), H=H, rpm=rpm, Bstar=fm.Bstar, K=fm.K)

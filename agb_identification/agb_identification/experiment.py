"""Simulated hammer test on the plant model (core, no ROS), and the model's own modes.

:func:`impact_test` runs a :class:`agb_plant_sim.plant.PlantSimulation` at a
constant speed the way the rig is tested (thesis §2.3.1, J2, J3): settle the
unbalance response, record a reference without impact, then a vertical and a
horizontal half-sine hammer impact on the disc, each followed by a quiet
window. It returns the continuous stream that
:func:`agb_identification.pipeline.identify_stream` takes, with the same
sample conventions as ``plant_node``: ``force[k]`` acts over sample k,
``y[k]`` and ``angle[k]`` are the measurement at sample k.

:func:`plant_modes` gives the complex modes of the FE model at the same speed
with the plant's own bearing coefficients (``plant.K[i]``, ``plant.D[i]`` at
the speed grid point), the reference the identification is compared with.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agb_common.results import ResultMapping

__all__ = ["half_sine", "impact_test", "plant_modes", "ImpactTest"]


@dataclass(frozen=True, eq=False)
class ImpactTest(ResultMapping):
    """The stream of one simulated hammer test (N samples).

    Also a read-only mapping over these fields (``test["y"]``), as the dict it replaces.

    Attributes
    ----------
    y : ndarray, shape (N, 2)
        Measured disc displacement (X, Y) [m].
    angle : ndarray, shape (N,)
        Encoder angle [rad].
    omega : ndarray, shape (N,)
        Spin speed [rad/s].
    force : ndarray, shape (N, 2)
        Hammer force on the disc (X, Y), acting over sample k [N].
    dt : float
        Sample time [s].
    rpm : float
        Test speed [rpm].
    journal : ndarray, shape (N, 2), or None
        Journal displacement [m] (None for a model without a journal).
    onsets : list of int
        Samples of the vertical and the horizontal impact.
    peak : float
        Hammer peak force [N].
    duration : float
        Hammer pulse duration [s].
    touchdown : bool
        Whether the journal reached the touchdown limit during the test.
    """

    y: np.ndarray
    angle: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    dt: float
    rpm: float
    journal: np.ndarray | None
    onsets: list[int]
    peak: float
    duration: float
    touchdown: bool


#: longest simulated test segment [s] (settle, reference, window, rest): 600 s is 3
#: million steps at 5 kHz; a longer one is an input error, not a hammer test
MAX_SEGMENT = 600.0


def _check(name: str, v: Any, lo: float, hi: float, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not lo <= v <= hi:
        raise ValueError(f"{name} must be a number in [{lo:g}, {hi:g}] {unit}, got {v!r}")
    return float(v)


def half_sine(peak: float, duration: float, dt: float) -> np.ndarray:
    """Samples of a half-sine pulse (the plant node's hammer).

    Parameters
    ----------
    peak : float
        Peak force [N], finite.
    duration : float
        Pulse duration [s], in [dt/2, 1 s].
    dt : float
        Sample time [s].

    Returns
    -------
    ndarray, shape (n,)
        n = round(duration/dt) samples ``peak sin(pi (i + 1/2) / n)`` [N].
    """
    dt = _check("sample time dt", dt, 1e-9, 1.0, "s")
    duration = _check("pulse duration", duration, 0.5 * dt, 1.0, "s")
    _check("pulse peak", peak, -1e9, 1e9, "N")
    n = max(1, int(round(duration / dt)))
    return peak * np.sin(math.pi * (np.arange(n) + 0.5) / n)


def impact_test(sim: Any, rpm: float, *, peak: float = 20.0, duration: float = 1.0e-3,
                settle: float = 0.3, reference: float = 0.2, window: float = 0.2,
                rest: float = 0.05) -> ImpactTest:
    """Stream of a vertical then a horizontal impact at constant speed.

    Parameters
    ----------
    sim : PlantSimulation
        The plant, advanced in place.
    rpm : float
        Test speed [rpm].
    peak : float
        Hammer peak force [N].
    duration : float
        Half-sine duration [s].
    settle : float
        Time before the reference (unbalance transient) [s].
    reference : float
        Stretch without impact [s] (extended to two revolutions at low speed).
    window : float
        Recorded time after each impact [s].
    rest : float
        Decay after each window before the next impact [s].

    Returns
    -------
    ImpactTest
        The recorded stream.
    """
    dt = sim.dt
    _check("rpm", rpm, 0.0, 1e6, "rpm")
    for name, v in (("settle", settle), ("reference", reference), ("window", window), ("rest", rest)):
        _check(name, v, 0.0, MAX_SEGMENT, "s")
    w = rpm * math.pi / 30
    sim.omega = sim.omega_target = w
    pulse = half_sine(peak, duration, dt)
    if w > 0:
        reference = max(reference, 2 * 2 * math.pi / w)
    n_settle, n_ref = int(round(settle / dt)), int(round(reference / dt))
    n_win = int(round((window + rest) / dt))
    n = n_ref + 2 * n_win
    force = np.zeros((n, 2))
    force[n_ref:n_ref + len(pulse), 0] = pulse
    force[n_ref + n_win:n_ref + n_win + len(pulse), 1] = pulse
    u = np.zeros(2)
    for _ in range(n_settle):
        sim.step(u)
    y, angle, omega, journal = (np.empty((n, 2)), np.empty(n), np.empty(n), np.full((n, 2), np.nan))
    has_journal = hasattr(sim.plant, "i_journal")
    for k in range(n):
        m = sim.measurement()
        y[k] = m["x"], m["y"]
        angle[k], omega[k] = m["angle"], m["omega"]
        if has_journal:
            journal[k] = sim.plant.z[sim.plant.i_journal]
        sim.step(u, force[k])
    return ImpactTest(y=y, angle=angle, omega=omega, force=force, dt=dt, rpm=rpm,
                      journal=journal if has_journal else None, onsets=[n_ref, n_ref + n_win],
                      peak=peak, duration=duration, touchdown=sim.touchdown)


def plant_modes(sim: Any, rpm: float, n_modes: int = 4) -> Any:
    """Modes of the FE plant with the plant's own bearing coefficients.

    Parameters
    ----------
    sim : PlantSimulation
        With the ``fe_linear`` plant.
    rpm : float
        Speed [rpm]; must be a grid speed of the plant.
    n_modes : int
        Number of modes.

    Returns
    -------
    object
        The result of ``rotor.modal`` with ``with_gas_bearing`` at that speed.
    """
    from agb_plant_sim.rotor.modal import modal
    from agb_plant_sim.rotor.rig import with_gas_bearing

    p = sim.plant
    if not hasattr(p, "speeds_rpm"):
        raise ValueError("plant_modes needs the fe_linear plant")
    i = int(np.argmin(np.abs(p.speeds_rpm - rpm)))
    if abs(p.speeds_rpm[i] - rpm) > 1e-9:
        raise ValueError(f"{rpm} rpm is not on the plant's speed grid {p.speeds_rpm.tolist()}")
    return modal(p.model, rpm * math.pi / 30, bearings=with_gas_bearing(p.model, p.K[i], p.D[i]),
                 n_modes=n_modes, iterate=False)

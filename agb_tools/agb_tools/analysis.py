"""Analysis of recorded run-ups: speed-resolved amplitudes from a bag.

``runup_arrays`` turns a run-up bag into aligned arrays (time, step, disc X,
Y, speed, encoder angle). ``synchronous_amplitude`` extracts the 1X
(once-per-revolution) component of each axis over consecutive windows of
whole revolutions, by projecting on exp(-i·angle) of the encoder, and
``envelope`` the peak radial displacement per window.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agb_tools.bag import fields, read_bag

__all__ = ["runup_arrays", "synchronous_amplitude", "envelope", "amplitude_at", "waterfall"]


def runup_arrays(bag: str | Path, namespace: str = "/agb") -> dict[str, np.ndarray]:
    recs = read_bag(bag, [f"{namespace}/displacement", f"{namespace}/speed"])
    d = fields(recs[f"{namespace}/displacement"], "step", "x", "y")
    s = fields(recs[f"{namespace}/speed"], "step", "omega", "angle")
    # align on the step index (both are published every step)
    common, i_d, i_s = np.intersect1d(d["step"], s["step"], return_indices=True)
    return {"step": common, "x": d["x"][i_d], "y": d["y"][i_d],
            "omega": s["omega"][i_s], "angle": s["angle"][i_s]}


def _windows(angle: np.ndarray, revs: int) -> list[slice]:
    """Slices covering ``revs`` whole revolutions each (by the encoder angle)."""
    turns = np.cumsum(np.r_[0.0, np.mod(np.diff(angle), 2 * math.pi)]) / (2 * math.pi)
    edges = np.searchsorted(turns, np.arange(0.0, turns[-1], revs))
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b - a >= 8]


def synchronous_amplitude(a: dict[str, np.ndarray], revs: int = 4) -> dict[str, np.ndarray]:
    """1X amplitude [m] and phase [rad] of X and Y per window of ``revs`` revolutions."""
    out = {k: [] for k in ("rpm", "x_amp", "y_amp", "x_phase", "y_phase")}
    for sl in _windows(a["angle"], revs):
        e = np.exp(-1j * a["angle"][sl])
        for ax in ("x", "y"):
            sig = a[ax][sl] - a[ax][sl].mean()
            c = 2 * np.mean(sig * e)
            out[f"{ax}_amp"].append(abs(c))
            out[f"{ax}_phase"].append(np.angle(c))
        out["rpm"].append(np.mean(a["omega"][sl]) * 60 / (2 * math.pi))
    return {k: np.array(v) for k, v in out.items()}


def envelope(a: dict[str, np.ndarray], revs: int = 4) -> dict[str, np.ndarray]:
    """Peak radial displacement sqrt(x²+y²) [m] per window of ``revs`` revolutions."""
    r = np.hypot(a["x"], a["y"])
    rpm, peak = [], []
    for sl in _windows(a["angle"], revs):
        rpm.append(np.mean(a["omega"][sl]) * 60 / (2 * math.pi))
        peak.append(r[sl].max())
    return {"rpm": np.array(rpm), "peak": np.array(peak)}


def amplitude_at(curve_rpm: np.ndarray, curve_val: np.ndarray, rpm: float) -> float:
    """Value of a speed-resolved curve at ``rpm`` (linear interpolation)."""
    order = np.argsort(curve_rpm)
    return float(np.interp(rpm, curve_rpm[order], curve_val[order]))


def waterfall(a: dict[str, np.ndarray], dt: float, window: float = 0.05, fmax: float = 600.0,
              axis: str = "x") -> dict[str, np.ndarray]:
    """Spectra of one axis over consecutive windows of ``window`` seconds
    (Hann-windowed, amplitude-corrected, zero-padded to 4x): the waterfall of
    thesis Figs. 4.7-4.8. Returns ``rpm`` (n,), ``freq_hz`` (m,) and ``amp``
    (n, m) in metres."""
    n = max(16, int(round(window / dt)))
    sig = a[axis]
    nwin = len(sig) // n
    if nwin < 1:
        raise ValueError(f"record of {len(sig)} samples is shorter than one {window} s window")
    w = np.hanning(n)
    nfft = 4 * n
    f = np.fft.rfftfreq(nfft, dt)
    keep = f <= fmax
    segs = sig[:nwin * n].reshape(nwin, n)
    segs = segs - segs.mean(axis=1, keepdims=True)
    amp = 2 * np.abs(np.fft.rfft(segs * w, nfft, axis=1)) / w.sum()
    rpm = a["omega"][:nwin * n].reshape(nwin, n).mean(axis=1) * 60 / (2 * math.pi)
    return {"rpm": rpm, "freq_hz": f[keep], "amp": amp[:, keep]}

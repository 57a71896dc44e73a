"""Figures (PNG) of agb results; matplotlib with the Agg backend."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agb_tools.plotting import pyplot as _pyplot  # the backend is chosen there (Agg)

__all__ = ["runup_envelope_figure", "waterfall_figure", "save_figure", "sync_1x_figure", "orbits_figure",
           "plot_campbell", "plot_unbalance", "touchdown_figure"]


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> str:
    """Lay out, write (creating the folder) and close a figure; returns the path."""
    path = Path(path)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    _pyplot().close(fig)
    return str(path)

_STYLE = {"off": dict(color="0.35", ls="--"), "p": dict(color="tab:orange"),
          "pid": dict(color="tab:blue"), "lqr": dict(color="tab:green"),
          "pid_retuned": dict(color="tab:purple"), "lqr_scheduled": dict(color="tab:red", ls="-.")}


def runup_envelope_figure(curves: dict[str, Any], limit: float, path: str | Path, title: str = "") -> str:
    """Run-up envelope (J4 Fig. 9 style): peak radial disc displacement and
    1X amplitude against speed, one line per controller mode."""
    fig, (ax1, ax2) = _pyplot().subplots(2, 1, figsize=(8, 7), sharex=True)
    for mode, c in curves.items():
        st = _STYLE.get(mode, {})
        ax1.plot(c["envelope"]["rpm"], c["envelope"]["peak"] * 1e6, label=mode, **st)
        ax2.plot(c["sync"]["rpm"], c["sync"]["x_amp"] * 1e6, label=f"{mode}: X (vertical)", **st)
        ax2.plot(c["sync"]["rpm"], c["sync"]["y_amp"] * 1e6, label=f"{mode}: Y (horizontal)",
                 **{**st, "alpha": 0.6, "lw": 0.9})
    ax1.axhline(limit * 1e6, color="tab:red", lw=1.0, label="displacement limit")
    ax1.set_ylabel("peak radial displacement [µm]")
    ax2.set_ylabel("1X amplitude [µm]")
    ax2.set_xlabel("rotor speed [rpm]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title(title or "Unbalance run-up at the disc")
    return save_figure(fig, path)


def waterfall_figure(wf: Mapping[str, Any], path: str | Path, title: str = "") -> str:
    """Waterfall (thesis Figs. 4.7-4.8): spectrum lines stacked by speed, with
    the 1X and 2X orders."""
    import numpy as np
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 6))
    amp = wf["amp"] * 1e6
    scale = 0.9 * np.diff(wf["rpm"]).mean() * 3 / max(amp.max(), 1e-12) if len(wf["rpm"]) > 1 else 1.0
    step = max(1, len(wf["rpm"]) // 40)
    for i in range(0, len(wf["rpm"]), step):
        ax.plot(wf["freq_hz"], wf["rpm"][i] + scale * amp[i], color="tab:blue", lw=0.7)
    r = np.array([wf["rpm"].min(), wf["rpm"].max()])
    ax.plot(r / 60, r, "k--", lw=0.8, label="1X")
    ax.plot(2 * r / 60, r, "k:", lw=0.8, label="2X")
    ax.set_xlim(0, wf["freq_hz"].max())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"rotor speed [rpm]  (lines: amplitude, {scale:.2g} rpm per um)")
    ax.set_title(title or "Waterfall of the vertical disc displacement")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def sync_1x_figure(sync: Mapping[str, Any], path: str | Path, title: str = "") -> str:
    """1X amplitude and phase against speed (Bode plot of the unbalance response)."""
    import numpy as np
    fig, (ax1, ax2) = _pyplot().subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, name in (("x", "X (vertical)"), ("y", "Y (horizontal)")):
        ax1.plot(sync["rpm"], sync[f"{ax}_amp"] * 1e6, label=name)
        ax2.plot(sync["rpm"], np.degrees(np.unwrap(sync[f"{ax}_phase"])), label=name)
    ax1.set_ylabel("1X amplitude [µm]")
    ax2.set_ylabel("1X phase [deg] (to encoder zero)")
    ax2.set_xlabel("rotor speed [rpm]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title(title or "Synchronous (1X) response")
    return save_figure(fig, path)


def orbits_figure(orbits: list[dict[str, Any]], path: str | Path, limit: float | None = None, title: str = "") -> str:
    """Disc orbits (Y horizontal, X vertical and positive down) at several speeds."""
    import numpy as np
    n = max(1, len(orbits))
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = _pyplot().subplots(rows, cols, figsize=(3.3 * cols, 3.3 * rows), squeeze=False)
    for ax, o in zip(axes.flat, orbits):
        ax.plot(o["y"] * 1e6, o["x"] * 1e6, lw=0.8)
        if limit:
            th = np.linspace(0, 2 * np.pi, 200)
            ax.plot(limit * 1e6 * np.cos(th), limit * 1e6 * np.sin(th), color="tab:red", lw=0.6)
        ax.set_aspect("equal", "datalim")
        ax.invert_yaxis()                       # X down
        ax.set_title(f"{o['label']} ({o['rpm']:.0f} rpm)", fontsize=8)
        ax.set_xlabel("Y [µm]", fontsize=8)
        ax.set_ylabel("X (down) [µm]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(orbits):]:
        ax.axis("off")
    fig.suptitle(title or "Disc orbits", fontsize=10)
    return save_figure(fig, path)


def hysteresis_axes(ax: Any, ol: dict[str, Any], cl: dict[str, Any], w_ol: float, w_cl: float, u_max: float,
                    travel: float, source: str = "", xlabel: str = "Input voltage [V]") -> None:
    """Thesis Fig. 2.9 on ``ax``: settled valve position against the stair voltage, open
    loop (``ol``) and with the PD loop (``cl``), hysteresis widths ``w_*`` as fractions of
    the travel [m] in the legend; ``source`` is appended to the labels (e.g. ", from the bag")."""
    um = 1e6
    ax.plot(ol["levels"], ol["settled"] * um, "o-", color="C0", ms=4,
            label=f"No control{source} (width {100 * w_ol:.1f} %)")
    ax.plot(cl["levels"], cl["settled"] * um, "s-", color="C3", ms=4,
            label=f"With PD control{source} (width {100 * w_cl:.2f} %)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("Valve position [µm]")
    ax.set_xlim(0, u_max)
    ax.set_ylim(0, travel * um * 1.05)
    ax.grid(True, alpha=0.3)


def touchdown_figure(runs: dict[str, Any], clearance: float, path: str | Path, title: str = "") -> str:
    """Journal orbits in the bearing with the sleeve (contact circle, radius
    ``clearance`` [m]) and the contact force against speed, one line per
    controller mode. ``runs[mode]`` = dict of arrays ``ex``, ``ey`` [m],
    ``rpm``, ``contact_force`` [N] (bearing_state of a run-up)."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.5), gridspec_kw=dict(width_ratios=[1, 1.3]))
    t = np.linspace(0, 2 * np.pi, 361)
    c = clearance * 1e6
    ax1.plot(c * np.sin(t), c * np.cos(t), color="k", lw=1.5, label=f"sleeve (|e| = {c:.0f} um)")
    for mode, r in runs.items():
        st = _STYLE.get(mode, {})
        # X down: draw Y to the right, X downward (the rig's view from the disc end)
        ax1.plot(r["ey"] * 1e6, r["ex"] * 1e6, lw=0.5, label=mode, **{k: v for k, v in st.items() if k != "ls"})
        ax2.plot(r["rpm"], r["contact_force"], label=f"{mode}: {int(r.get('events', 0))} contact events, "
                 f"peak {float(np.max(r['contact_force'], initial=0.0)):.0f} N", **st)
    ax1.set_aspect("equal")
    ax1.invert_yaxis()
    ax1.set_xlabel("eY (horizontal) [um]")
    ax1.set_ylabel("eX (vertical, down) [um]")
    ax1.set_title("journal in the bearing")
    ax1.legend(fontsize=8, loc="upper right")
    ax2.set_xlabel("speed [rpm]")
    ax2.set_ylabel("normal contact force (peak per bearing_state) [N]")
    ax2.set_title("touchdown")
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_campbell(c: Any, ax: Any = None) -> Any:
    """Campbell diagram: damped natural frequencies against speed, whirl marked, 1X line.

    Parameters
    ----------
    c : Campbell
        Result of :func:`agb_plant_sim.rotor.campbell` (speeds [rpm], frequencies [Hz]).
    ax : matplotlib Axes, optional
        Axes to draw on (default: a new 7 x 5 in figure).

    Returns
    -------
    matplotlib Axes
        The axes drawn on (``ax.figure`` to save it).
    """
    if ax is None:
        _fig, ax = _pyplot().subplots(figsize=(7, 5))
    for i in range(c.freq_hz.shape[1]):
        f = c.freq_hz[:, i]
        fw = np.array([d == "F" for d in c.direction[:, i]])
        bw = np.array([d == "B" for d in c.direction[:, i]])
        ln = ~(fw | bw)
        ax.plot(c.speeds_rpm, f, color="0.7", lw=0.8)
        ax.plot(c.speeds_rpm[fw], f[fw], "^", color="C3", ms=4, label="forward" if i == 0 else None)
        ax.plot(c.speeds_rpm[bw], f[bw], "v", color="C0", ms=4, label="backward" if i == 0 else None)
        ax.plot(c.speeds_rpm[ln], f[ln], "o", color="0.4", ms=3,
                label="planar (no whirl sense)" if i == 0 and ln.any() else None)
    ax.plot(c.speeds_rpm, c.speeds_rpm / 60, "k--", lw=1, label="1X")
    for d in c.critical:
        ax.plot(d["rpm"], d["freq_hz"], "ko", mfc="none", ms=8)
        ax.annotate(f"{d['rpm']:.0f} rpm", (d["rpm"], d["freq_hz"]), textcoords="offset points",
                    xytext=(5, -12 if d["whirl"] == "B" else 6), fontsize=8)
    fmax = np.nanmax(c.freq_hz[:, :min(4, c.freq_hz.shape[1])]) * 1.3
    ax.set_ylim(0, fmax)
    ax.set_xlabel("spin speed [rpm]")
    ax.set_ylabel("damped natural frequency [Hz]")
    ax.set_title("Campbell diagram, rotor on gas + ball bearings")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    return ax


def plot_unbalance(u: Any, axes: Any = None, *, unbalance_kgm: float, node: int) -> Any:
    """Unbalance response: amplitudes (log) and unwrapped phase lags against speed.

    Parameters
    ----------
    u : UnbalanceResponse
        Result of :func:`agb_plant_sim.rotor.unbalance_response`.
    axes : pair of matplotlib Axes, optional
        (amplitude, phase) axes (default: a new 7 x 6 in figure, shared x).
    unbalance_kgm : float
        The unbalance m e, for the title [kg m].
    node : int
        The response node, for the title.

    Returns
    -------
    tuple of matplotlib Axes
        (amplitude, phase) axes drawn on.
    """
    if axes is None:
        _fig, axes = _pyplot().subplots(2, 1, figsize=(7, 6), sharex=True)
    a1, a2 = axes
    s = u["speeds_rpm"]
    a1.semilogy(s, u["amp_x"] * 1e6, label="x (vertical)")
    a1.semilogy(s, u["amp_y"] * 1e6, label="y (horizontal)")
    a1.semilogy(s, u["major_axis"] * 1e6, "k:", label="orbit semi-major axis")
    a1.set_ylabel("amplitude [um]")
    a1.set_title(f"unbalance response at node {node}, m e = {unbalance_kgm * 1e6:.1f} g mm")
    a1.grid(alpha=0.3, which="both")
    a1.legend()
    a2.plot(s, np.degrees(np.unwrap(np.radians(u["phase_x_deg"]))), label="x")
    a2.plot(s, np.degrees(np.unwrap(np.radians(u["phase_y_deg"]))), label="y")
    a2.set_ylabel("phase lag [deg] (unwrapped)")
    a2.legend()
    a2.set_xlabel("spin speed [rpm]")
    a2.grid(alpha=0.3)
    return a1, a2

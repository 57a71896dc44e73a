"""PNG figures of the scoreboard: model curves per calibration set beside the
thesis' ranges (shaded), in the layout of the thesis figures."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agb_tools.figures import save_figure
from agb_tools.plotting import pyplot as _pyplot

__all__ = ["validation_figures"]

_C = {"nominal": "tab:gray", "previous": "tab:orange", "housing": "tab:purple", "fitted": "tab:blue"}


def _c(name: str) -> str | None:
    return _C.get(name, None)


def validation_figures(docs: dict[str, dict[str, Any]], cols: dict[str, list[dict[str, Any]]],
                       out: Path) -> list[str]:
    plt = _pyplot()
    figs = []
    # 1. thesis Fig. 4.2 / J2 Figs. 9-10: four injectors, 7 bar, 0 and 5 V
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    bands = {("5V", 0): (120, 155), ("5V", 1): (0.01, 0.07), ("0V", 0): (122, 150), ("0V", 1): (0.005, 0.06)}
    for j, v in enumerate(("5V", "0V")):
        for i in (0, 1):
            a = ax[i, j]
            lo, hi = bands[v, i]
            a.axhspan(lo, hi, color="0.85", label="thesis range")
            for n, d in docs.items():
                c = d["curves"]["modal_7bar"]["modal7"][f"four_{v}"]
                arr = np.array(c["f" if i == 0 else "zeta"])
                a.plot(c["rpm"], arr[:, 0], "v-", color=_c(n), label=f"{n} backward")
                a.plot(c["rpm"], arr[:, 1], "s--", color=_c(n), label=f"{n} forward")
            a.set_ylabel("natural frequency (Hz)" if i == 0 else "damping ratio (-)")
            a.set_title(f"four injectors, 7 bar, {v} ({'Fig. 4.2' if v == '5V' else 'J2 Figs. 9-10'})")
            if i == 1:
                a.set_xlabel("rotor speed (rpm)")
    ax[0, 0].legend(fontsize=7)
    figs.append(save_figure(fig, out / "validate_fig42_j2.png"))
    # 2. Fig. 4.1
    fig, a = plt.subplots(figsize=(7, 4.5))
    a.axhspan(-6, 8, color="0.9", label="plotted range -6..+8 um")
    for n, d in docs.items():
        c = d["curves"]["equilibrium_fig41"]["fig41"]
        for p, ls in (("4bar", "-"), ("6bar", "--"), ("8bar", ":")):
            a.plot(c["rpm"], c[p], ls, color=_c(n), label=f"{n} {p}")
    a.set_xlabel("rotor speed (rpm)"); a.set_ylabel("vertical position, up (um)")
    a.set_title("thesis Fig. 4.1: one bottom injector, Cd 0.0097")
    a.legend(fontsize=7, ncol=2)
    figs.append(save_figure(fig, out / "validate_fig41.png"))
    # 3. J4 Fig. 9 run-up envelope
    fig, a = plt.subplots(figsize=(8, 4.5))
    for n, d in docs.items():
        c = d["curves"]["closed_loop_time"]["runup"]
        for mode, ls in (("off", "--"), ("pid", "-"), ("lqr", ":"), ("pid_retuned", "-.")):
            if mode in c:
                lab = f"{n} {mode}" + (" (not the thesis' gains)" if mode == "pid_retuned" else "")
                a.plot(c[mode]["rpm"], c[mode]["peak_um"], ls, color=_c(n), label=lab)
    a.axhline(20.0, color="k", lw=0.8, label="J4 displacement limit 20 um")
    a.axvspan(7000, 8000, color="0.9", label="J4 critical speeds")
    a.set_xlabel("rotor speed (rpm)"); a.set_ylabel("peak radial disc displacement (um)")
    a.set_title("J4 Fig. 9: run-up 1,000-11,000 rpm, 4 bar, 5 V")
    a.legend(fontsize=7, ncol=2)
    figs.append(save_figure(fig, out / "validate_runup.png"))
    # 4. J4 Fig. 6 FRF
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for n, d in docs.items():
        c = d["curves"]["controllers"]["fig6"]
        for k, ls in (("open", "--"), ("pid", "-"), ("lqr", ":"), ("pid_retuned", "-.")):
            if k not in c:
                continue
            H = np.array(c[k])
            for i in (0, 1):
                ax[i].plot(c["f"], H[i] * 1e6, ls, color=_c(n), label=f"{n} {k}")
    for i, t in enumerate(("vertical", "horizontal")):
        ax[i].set_title(f"J4 Fig. 6: {t} FRF to a disc force, 0 rpm, 4 bar")
        ax[i].set_xlabel("frequency (Hz)"); ax[i].set_ylabel("um/N")
    ax[0].legend(fontsize=7)
    figs.append(save_figure(fig, out / "validate_fig6.png"))
    # 5. residuals
    fig, a = plt.subplots(figsize=(12, 4.5))
    ids = [r["id"] for r in next(iter(cols.values()))]
    x = np.arange(len(ids))
    w = 0.8 / len(cols)
    for m, (n, rs) in enumerate(cols.items()):
        a.bar(x + m * w, [min(r["residual"], 10.0) for r in rs], w, color=_c(n), label=n)
    a.set_xticks(x + 0.4 - w / 2, ids, rotation=90, fontsize=6)
    a.set_ylabel("residual (band half-widths, 0 = pass, clipped at 10)")
    a.legend()
    figs.append(save_figure(fig, out / "validate_residuals.png"))
    return figs

"""Error of the fe_reduced plant against the full 144-state fe_linear model (issue 10).

    OMP_NUM_THREADS=1 python bench/reduction_error.py [--cutoffs 2000,2700,3500,5000,8000] [--out out]

Prints, per cut-off, the reduced size and the largest error over all 25 grid speeds
of the FRF over 0-1 kHz (continuous and as stepped at 5 kHz, relative to each FRF's
peak) from the journal force and the disc force to the disc, the journal gap and its
velocity, and of the 1X unbalance response of the disc; writes
``out/fe_reduced_error.png`` (FRF journal force -> disc and 1X unbalance response,
full vs reduced at the default cut-off).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("agb_plant_sim", "agb_tools"):
    sys.path.insert(0, str(ROOT / pkg))

import numpy as np  # noqa: E402

from agb_common.params import load  # noqa: E402
from agb_plant_sim.fe_reduced_plant import reduction_error  # noqa: E402


def figure(p, out: Path) -> Path:
    from agb_tools.plotting import pyplot
    plt = pyplot()

    from agb_plant_sim.plant import build_plant
    from agb_tools.figures import save_figure

    full = build_plant(load("plant", ["model=fe_linear"]))
    red = build_plant(load("plant", ["model=fe_reduced"]))
    f = np.linspace(1.0, 1000.0, 500)
    n = full.n
    m = full.model
    g, d = m.meta["gas_bearing_node"], m.meta["sensor_node"]
    E = np.zeros((n, 4))
    E[n // 2:, 0:2] = m.Minv @ m.bearing_input("gas", g)
    E[n // 2:, 2:4] = m.Minv[:, [4 * d, 4 * d + 1]]
    As = full.state_matrices()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, c in ((0, "C0"), (16, "C3")):
        Hf = np.array([np.linalg.solve(2j * np.pi * x * np.eye(n) - As[i], E[:, 0])[4 * d] for x in f])
        Hr = red.modal.frf(i, f)[:, 0, 0]
        rpm = full.speeds_rpm[i]
        a1.semilogy(f, np.abs(Hf) * 1e6, color=c, lw=2.5, alpha=0.4, label=f"full 144 states, {rpm:.0f} rpm")
        a1.semilogy(f, np.abs(Hr) * 1e6, "--", color=c, lw=1, label=f"reduced {red.modal.r} states, {rpm:.0f} rpm")
    a1.set_xlabel("frequency [Hz]")
    a1.set_ylabel("|x_disc / F_journal,x| [um/N]")
    a1.set_title(f"FRF journal force -> disc, cut-off {red.cutoff_hz:.0f} Hz")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    me = load("plant").float("unbalance.me")
    W = full.speeds_rpm * np.pi / 30
    fu = np.array([0, 0, 1.0, -1j])
    uf = np.array([np.linalg.norm(np.linalg.solve(1j * w * np.eye(n) - As[i], E @ fu)[[4 * d, 4 * d + 1]])
                   for i, w in enumerate(W)]) * me * W ** 2
    mm = red.modal
    ur = np.array([np.linalg.norm(mm.Cr[i][:2] @ np.linalg.solve(1j * w * np.eye(mm.r) - mm.Ar[i], mm.Br[i] @ fu)
                                  + mm.D[i][:2] @ fu) for i, w in enumerate(W)]) * me * W ** 2
    a2.plot(full.speeds_rpm, uf * 1e6, "o-", color="0.6", lw=2.5, label="full 144 states")
    a2.plot(full.speeds_rpm, ur * 1e6, "x--", color="C3", label=f"reduced {mm.r} states")
    a2.set_xlabel("speed [rpm]")
    a2.set_ylabel("1X disc response |(x, y)| [um]")
    a2.set_title(f"unbalance {me * 1e6:.0f} g mm at the disc (grid speeds)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "fe_reduced_error.png"
    save_figure(fig, path, dpi=110)
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cutoffs", default="2000,2700,3500,5000,8000")
    ap.add_argument("--out", type=Path, default=Path("out"))
    a = ap.parse_args()
    p = load("plant")
    r = reduction_error(p, [float(x) for x in a.cutoffs.split(",")])
    keys = list(r["cutoffs"][0]["frf"])
    print(f"error vs the full model, max over {len(r['speeds_rpm'])} grid speeds, 0-1 kHz, relative to each "
          f"FRF's peak (output/input); stepped = ZOH at {1 / r['dt']:.0f} Hz")
    print(f"{'cut-off':>8} {'states':>6} {'kind':>8} " + " ".join(f"{k:>28}" for k in keys) + "   1X unbalance")
    for row in r["cutoffs"]:
        for kind in ("frf", "frf_stepped"):
            print(f"{row['cutoff_hz']:8.0f} {row['states']:6d} {'cont.' if kind == 'frf' else 'stepped':>8} "
                  + " ".join(f"{row[kind][k]:28.1e}" for k in keys)
                  + (f"   {row['unbalance_1x']:.1e}" if kind == "frf" else ""))
        print(f"{'':16}without the static residual, continuous, disc outputs: {row['no_residual_frf']:.1e}")
    print(f"figure: {figure(p, a.out)}")


if __name__ == "__main__":
    main()

"""Benchmark of the rotor analyses (issues 3 and 10): python bench/bench_rotor.py

Threads pinned to 1 before numpy is imported. Times, best of repeats (median too):
  * a modal solve at 8,000 rpm, 8 modes with shapes: on the fixed reduced basis with
    its error check (``modal(method="reduced")``), and the full 144-state solve;
  * a 25-speed Campbell 0-12,000 rpm, 8 branches, critical speeds refined by Brent:
    reduced (default) and full;
  * the reduced basis (built once per model) and the model assembly;
and, measured side by side in the same run, ROSS 3 on the same geometry (17 Timoshenko
elements, the disc, both bearings with the same K and D), run in a side venv
(``$AGB_ROSS_PYTHON``, default ``.ross-venv/bin/python`` of the checkout; skipped with
a message when absent). ROSS's frequencies are checked against agb's before the
times are compared. Set up the side venv (never a dependency of agb) with
    python3.12 -m venv .ross-venv && .ross-venv/bin/pip install ross-rotordynamics==3.0.0
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("agb_plant_sim", "agb_tools"):
    sys.path.insert(0, str(ROOT / pkg))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from benchlib import Report, best_of  # noqa: E402

from agb_plant_sim.rotor import campbell, modal  # noqa: E402
from agb_plant_sim.rotor.reduced import ReducedRotor  # noqa: E402
from agb_plant_sim.rotor.rig import build_rig, load_rig_params  # noqa: E402

RPM = np.pi / 30
N_MODES = 8
SPEEDS = np.linspace(0, 12000, 25)
W_MODAL = 8000 * RPM
#: agreement asked of ROSS before its times are compared (the two Timoshenko codes
#: differ only in the shear coefficient of the two sleeve elements)
ROSS_AGREE = 1e-4


def ross_python() -> Path | None:
    p = Path(os.environ.get("AGB_ROSS_PYTHON", ROOT / ".ross-venv" / "bin" / "python"))
    return p if p.exists() else None


def rig_spec(model, repeats_modal=20, repeats_campbell=3) -> dict:
    """The assembled agb rotor as plain numbers for bench/ross_side.py."""
    return {"elements": [{"L": float(model.lengths[i]), "od": float(model.od[i]),
                          "idia": float(model.idia[i]), "E": float(model.E[i]),
                          "G": float(model.G_shear[i]), "rho": float(model.rho[i])}
                         for i in range(model.ne)],
            "discs": [{"node": d.node, "m": d.m, "Id": d.Id, "Ip": d.Ip} for d in model.discs],
            "bearings": [{"node": b.node, "name": b.name, "K": b.coefficients(0.0)[0].tolist(),
                          "D": b.coefficients(0.0)[1].tolist()} for b in model.bearings],
            # flexible bearing housings (rotor/bearing_support.py): a mass on springs and
            # dampers to ground, the bearing's film between the journal and it
            "supports": [{"bearing": sp.bearing, "m": sp.mass, "k": list(sp.k), "c": list(sp.c)}
                         for sp in model.supports],
            "n_modes": N_MODES, "modal_speed": W_MODAL, "speeds": (SPEEDS * RPM).tolist(),
            "repeats_modal": repeats_modal, "repeats_campbell": repeats_campbell}


def run_ross(model) -> dict | str:
    py = ross_python()
    if py is None:
        return ("ROSS not installed: skipping the ROSS comparison (side venv: python3.12 -m venv "
                ".ross-venv && .ross-venv/bin/pip install ross-rotordynamics==3.0.0, or set AGB_ROSS_PYTHON)")
    proc = subprocess.run([str(py), str(Path(__file__).with_name("ross_side.py"))],
                          input=json.dumps(rig_spec(model)), capture_output=True, text=True,
                          env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"))
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("ROSS_JSON ")]
    if proc.returncode or not lines:
        return f"ROSS run failed ({py}, exit {proc.returncode}): {proc.stderr.strip()[-400:]}"
    return json.loads(lines[-1][len("ROSS_JSON "):])


def agb_times(model, rep):
    t = {}
    t["modal_red"] = best_of(lambda: modal(model, W_MODAL, n_modes=N_MODES, method="reduced"),
                             rep["modal"])
    t["camp_red"] = best_of(lambda: campbell(model, SPEEDS, N_MODES), rep["campbell"])
    return t


def main():
    rep = Report("rotor")
    p = load_rig_params()
    model = build_rig(p)
    reps = {"modal": 200, "campbell": 20}
    print(f"numpy {np.__version__}, threads pinned to 1, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    # accuracy of the reduced solves against the full one (the check's bound, and actual)
    full_m = modal(model, W_MODAL, n_modes=N_MODES)
    red_m = modal(model, W_MODAL, n_modes=N_MODES, method="reduced")
    full_c = campbell(model, SPEEDS, N_MODES, method="full")
    red_c = campbell(model, SPEEDS, N_MODES)
    err_m = float(np.max(np.abs(red_m.eigenvalues - full_m.eigenvalues) / np.abs(full_m.eigenvalues)))
    err_c = float(np.nanmax(np.abs(red_c.freq_hz / full_c.freq_hz - 1)))
    err_cs = max(abs(a["rpm"] / b["rpm"] - 1) for a, b in zip(red_c.critical, full_c.critical))
    rr = ReducedRotor.of(model, N_MODES)
    rep.note(f"reduced basis: r = {rr.r} of {model.ndof} DOFs ({2 * rr.r} states), complement gap "
             f"{rr.w_gap / 2 / np.pi:.0f} Hz; modal at 8,000 rpm: method {red_m.method}, max bound "
             f"{np.max(red_m.error_estimate):.1e}, actual max |dlambda|/|lambda| {err_m:.1e}; Campbell: "
             f"{red_c.fallbacks} fallbacks, max |df|/f {err_c:.1e}, critical speeds {err_cs:.1e} "
             f"({', '.join(f'{d['rpm']:.1f}' for d in red_c.critical)} rpm)")

    # agb timings, ROSS in its side venv, agb again: best of both agb rounds
    t1 = agb_times(model, reps)
    ross = run_ross(model)
    t2 = agb_times(model, reps)
    best = {k: (min(t1[k][0], t2[k][0]), float(np.median([t1[k][1], t2[k][1]]))) for k in t1}
    if isinstance(ross, str):
        rep.note(ross)
        floor_m = floor_c = None
    else:
        fr = np.array(ross["modal_freq_hz"])
        dm = max(float(np.min(np.abs(fr / f - 1))) for f in full_m.freq_hz)
        fc = np.array(ross["campbell_freq_hz"])
        dc = float(np.nanmax(np.abs(fc[:, :N_MODES] / full_c.freq_hz - 1)))
        agree = dm <= ROSS_AGREE and dc <= ROSS_AGREE
        rep.note(f"ROSS {ross['ross_version']} (numpy {ross['numpy']}): {ross['ndof']} DOFs "
                 f"({ross['dof_per_node']} per node), first {N_MODES} frequencies agree with agb's full "
                 f"solve to {dm:.1e} (8,000 rpm) and {dc:.1e} (Campbell grid): "
                 f"{'AGREE' if agree else 'DISAGREE, ratios not valid'} (limit {ROSS_AGREE:g})")
        floor_m = ross["modal_s"] if agree else None
        floor_c = ross["campbell_s"] if agree else None
        rep.add(f"ROSS run_modal 8,000 rpm (num_modes={ross['modal_num_modes']})", ross["modal_s"],
                median=ross["modal_median_s"], n=20)
        rep.add("ROSS run_campbell 25 speeds, 8 frequencies (no criticals)", ross["campbell_s"],
                median=ross["campbell_median_s"], n=3)
    rep.add("agb modal 8,000 rpm, 8 modes + shapes, reduced + check", best["modal_red"][0],
            median=best["modal_red"][1], n=2 * reps["modal"], floor=floor_m,
            floor_label="ROSS run_modal", ratio_label="x faster than ROSS")
    rep.add("agb Campbell 25 speeds, 8 branches + Brent criticals, reduced", best["camp_red"][0],
            median=best["camp_red"][1], n=2 * reps["campbell"], floor=floor_c,
            floor_label="ROSS run_campbell", ratio_label="x faster than ROSS")
    tf = best_of(lambda: modal(model, W_MODAL, n_modes=N_MODES), 50)
    rep.add("agb modal 8,000 rpm, 8 modes + shapes, full 144 states", tf[0], median=tf[1], n=50,
            floor=best["modal_red"][0], floor_label="reduced")
    tc = best_of(lambda: campbell(model, SPEEDS, N_MODES, method="full"), 5)
    rep.add("agb Campbell 25 speeds, 8 branches + Brent criticals, full", tc[0], median=tc[1], n=5,
            floor=best["camp_red"][0], floor_label="reduced")
    tb = best_of(lambda: ReducedRotor(model, N_MODES), 20)
    rep.add("agb reduced basis (once per model)", tb[0], median=tb[1], n=20)
    ta = best_of(lambda: build_rig(p), 50)
    rep.add("agb model assembly (M, K, G of 17 elements)", ta[0], median=ta[1], n=50)
    rep.note(f"issue 10 targets: modal <= 2 ms ({best['modal_red'][0] * 1e3:.2f} ms), Campbell <= 10 ms "
             f"({best['camp_red'][0] * 1e3:.2f} ms); load average at the end {os.getloadavg()[0]:.2f}")
    rep.emit()


if __name__ == "__main__":
    main()

"""Thesis-strict validation (issue 8): every row of the scoreboard
(agb_tools/validation/targets.py) against the active calibration set, with
the thesis' own criterion (band/threshold in the target, never widened). A
row the model misses is a strict xfail whose reason gives the measured value
and the cause, so a fix shows up as an XPASS failure.

Cost: one scoreboard evaluation (~20-40 s on a quiet 2-core machine from an
empty cache: the bearing tables of the plant, the closed-loop runs), shared
by all rows through a session fixture, cached on disk for later runs."""
from __future__ import annotations

import pytest

from agb_tools.validation import scoreboard as sb
from agb_tools.validation.targets import TARGETS

pytestmark = pytest.mark.validation

#: rows the active calibration misses: id -> "<model value> vs <thesis>: <cause>"
#: (set `fitted`, the active one: nominal h0 = 25 um, valve law n = 2.09, housing on 8.64 / 6.24 MN/m and
#: 1160 N s/m; numbers from `agb validate`)
_PID = ("J4's PID diverges statically in Y: KpY B*yy = 0.34e6 V/m x 8.4 N/V = 2.86 MN/m equals the 2.85 MN/m "
        "horizontal stiffness of film + housing at 4 bar (real pole +183 1/s at 7,000 rpm, +286 1/s at 0 rpm)")
MISSES: dict[str, str] = {
    "J1-T3-3bar": "+10.9 % at 60 % vs 5 %: the thesis' 3 bar column lacks the 10 krpm self-acting force "
                  "(its F60/F20 = 0.74 equals this model's at 2 krpm; tests/agb_plant_sim/test_bearing_thesis.py)",
    "J1-T4-3bar": "5.07 % vs 5 % (3 bar, 20 %): l0 = 9 mm was fitted to the CFD flows (Table 5), not to Table 4",
    "J1-T5": "5.006 % vs J1's 'under 5 %' (7 bar, 20 %): the l0 = 9 mm fit balances the three pressures",
    "Fig4.1-6bar": "+10.8..+14.5 um vs the plotted -6..+8 um: one bottom injector (J1's Cd 0.0097, l0 9 mm) at the "
                   "nominal h0 = 25 um lifts the journal too far; at 0 V the valve law is inert and the housing "
                   "only carries the load (36 um, set `previous`: +2.4..+2.7 um)",
    "Fig4.1-8bar": "+14.5..+19.8 um vs -6..+8 um: same cause (set `previous`: +8.4..+9.0 um)",
    "J2-caseA-fB": "78.4-84.3 Hz vs 35-75 Hz: the one-bottom-injector film at 5 V is stiffer than the rig's (the "
                   "calibration was fitted on four injectors only)",
    "J2-caseA-fF": "115.8-120.3 Hz vs 105-120 Hz (0.3 Hz over at 3,500 rpm): same cause",
    "J2-one-vs-four": "x15.5 vs 'ten-fold' (7.1-14.1): one injector zeta_1 0.43-0.71 against four injectors' 0.041",
    "trend-z-volt": "zeta_1 at 3 krpm 0.0437 / 0.0408 / 0.0939 at 0 / 5 / 7 V: falls by 0.003 from 0 to 5 V (the "
                    "strongly fed film's damping falls with voltage at the nominal 25 um; the housing damper "
                    "carries the mode), rises above 5 V",
    "J2-w1": "131.5 Hz vs 120 Hz (J2's own model, 7 bar 0 V 3 krpm here): the measured J2 0 V backward band "
             "122-134 Hz (a training row) sits above J2's theoretical value",
    "J2-w4": "272.9 Hz vs 290 Hz (-5.9 %, band 275.5-304.5): the housing's compliance lowers the span-bending pair",
    "J4-F12-130": "118.3 Hz vs 130 Hz at 11 krpm, no control: the housing support (8.64 / 6.24 MN/m) holds the "
                  "first pair at 118-128 Hz at 4 bar over the whole speed range",
    "J4-F12-150": "127.9 Hz vs 150 Hz: same cause; backward-forward split 9.6 Hz vs J4's 20 Hz",
    "J3-P-peak": "the horizontal FRF peak RISES with the P gain (0.0085 -> 0.0135 mm/N, 7 bar 2 krpm) vs falls: "
                 "the open loop is damped by the housing damper (zeta ~0.04) and the softening (-Kp B*yy up to "
                 "2.4 MN/m) raises the compliance faster than it adds squeeze damping",
    "J3-Kp-neg": "growth +0.11 1/s vs > 1 1/s: J3's -2e5 V/m (stiffening here, +2.4 MN/m) is stable on the "
                 "calibrated model, only the undamped 1.63 kHz shaft mode drifts (set `previous`: a 181 Hz mode "
                 "at +22 1/s)",
    "J4-RL-Kp": "stable for 4 % of J4's Kp sweep (static divergence past -0.15e6 V/m) vs the whole 0..-4e6 V/m: "
                "-Kp B* exceeds the film + housing stiffness; J4's range needs B*/K < 2.5e-7 m/V, this model "
                "has ~2.6e-6 m/V at 4 bar (B* ~9 N/V, K ~3.5 MN/m)",
    "J4-zeta-PID": "unstable loop (NaN) vs > 6: " + _PID,
    "J4-1X-PID": "NaN (uy on the +5 V rail 48 % of the window) vs > 50 %: " + _PID,
    "J4-F6-PID-X": "NaN (FRF of an unstable loop) vs a lower peak: " + _PID,
    "J4-F6-PID-Y": "NaN vs a lower peak: " + _PID,
    "J4-F9-off": "16.7 um at 7,660 rpm vs > 20 um: the housing damper damps the first pair to zeta 0.05-0.06 at "
                 "4 bar, and plant.yaml's assumed 3 g mm unbalance does not reach the limit",
    "J4-F9-PID": "25.8 um vs < 20 um: " + _PID + "; the peak comes at 1,100 rpm, right after the loop closes",
    "J4-PID-stable": "growth +286 1/s vs < 1 1/s: " + _PID,
    # NOT THESIS (pid_retuned, controller.yaml): shown so the retuned PID's limits stay known
    "RT-zeta": "x4.33 (forward x6.0) vs > 6: a gain margin of 2 on Kd against the span-bending flutter "
               "(Kd_crit 254 V s/m) caps the first mode at zeta 0.27 over the open loop's 0.063",
}


@pytest.fixture(scope="session")
def board():
    from agb_plant_sim.calibration import active_calibration
    doc = sb.evaluate(active_calibration(), progress=False)
    return {r["id"]: r for r in sb.rows(doc)}


def _param(t):
    if t.id in MISSES:
        return pytest.param(t.id, marks=pytest.mark.xfail(strict=True, reason=MISSES[t.id]), id=t.id)
    return pytest.param(t.id, id=t.id)


@pytest.mark.parametrize("tid", [_param(t) for t in TARGETS])
def test_thesis_row(board, tid):
    r = board[tid]
    assert r["pass"], (f"{tid}: model {r['model']} outside {r['lo']}..{r['hi']} {r['unit']} "
                       f"(x{r['scale']:g}); residual {r['residual']:.2f} ({r['source']})")


def test_scoreboard_is_complete(board):
    # >= 25 rows, both kinds, every row with source, lines and tolerance
    assert len(board) >= 25
    assert {r["kind"] for r in board.values()} == {"measured", "theoretical"}
    assert all(r["source"] and r["where"] and r["tolerance"] and r["operating_point"] for r in board.values())
    assert {r["split"] for r in board.values()} == {"train", "held-out", "check", "post-fit", "retuned"}
    # the non-thesis controller's rows say so
    assert all("NOT THE THESIS" in r["source"] for r in board.values() if r["split"] == "retuned")

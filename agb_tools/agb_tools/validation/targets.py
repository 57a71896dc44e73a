"""The scoreboard's rows: every quantitative thesis / J1-J4 result the model
can produce.

Each :class:`Target` names the thesis source (paper, figure/table/equation and
the line numbers in ``shared/seed/pierart-2016-active-gas-bearings-thesis.txt``),
whether the thesis value is MEASURED on the rig or THEORETICAL (the thesis'
own model / CFD), the operating point, the thesis value, the pass band
``[lo, hi]`` (``None``: one-sided) with the reason for the tolerance, the model
quantity (a key of :mod:`.studies`; two keys = a range [min, max] that must lie
inside the band) and its split:

* ``train``    fitted by :mod:`.calibrate`;
* ``held-out`` chosen BEFORE the fit (issue 8) and never fitted: the check of
  the calibration;
* ``check``    rows the calibration cannot change (J1's CFD geometry, Cd
  polynomial, valve hysteresis, shaft bending) or that are inputs;
* ``post-fit`` thesis rows added AFTER the calibration (issue 8, session 2:
  the stability of J4's loops, which the damping and FRF rows presuppose);
  never fitted, kept apart so the held-out set stays the one fixed before;
* ``retuned``  NOT thesis results: J4's claims evaluated with ``pid_retuned``
  (controller.yaml), a PID tuned on the calibrated model, not the thesis' gains.

Band conventions (issue 8): "> 50 %" means 0.5 exactly; "about ten times" is
the 1-2-5 preferred-number reading (closer to 10 than to 5 or 20: 7.1-14.1);
a plotted range is the plotted range (axis limits read from the text).
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Target", "TARGETS", "by_id"]


@dataclass(frozen=True)
class Target:
    id: str
    source: str
    where: str            # thesis text lines
    kind: str             # measured | theoretical
    op: str               # operating point
    thesis: str           # the thesis' value in its words/numbers
    lo: float | None
    hi: float | None
    tol: str              # tolerance and why
    q: tuple[str, ...]    # study quantity key(s): (k,) scalar or (kmin, kmax) range
    unit: str = ""
    scale: float = 1.0    # display multiplier
    split: str = "held-out"
    xfail_reason: str = ""  # filled by the validation tests' strict xfails (cause), not used to pass

    @property
    def centre(self) -> float | None:
        if self.lo is not None and self.hi is not None:
            return 0.5 * (self.lo + self.hi)
        return None

    @property
    def halfwidth(self) -> float:
        if self.lo is not None and self.hi is not None:
            return 0.5 * (self.hi - self.lo)
        ref = self.lo if self.lo is not None else self.hi
        return abs(ref) if ref else 1.0


FOUR_7 = "7 bar abs, four injectors"
J4OP = "4 bar abs, u0 = 5 V, four injectors"
_F5 = "5 % (thesis sec. 4.1 / J3: model-experiment frequency agreement 'below 5 %')"
_PLOT = "the plotted range (axis limits of the figure as printed in the text)"

TARGETS: list[Target] = [
    # ---------------------------------------------------------------- J1 (CFD geometry, 25 um)
    *[Target(f"J1-T3-{p}bar", f"J1 Table 3 (MRE annular, {p} bar)", "2562-2572", "theoretical",
             f"{p} bar abs, one bottom injector, e 20/40/60 %, 10 krpm, 0 V, h0 25 um", f"{v}",
             None, 0.05, "5 % (brief: reproduce a printed MRE force; J1's cylindrical vs annular columns differ < 2 %)",
             (f"j1_t3_{p}bar",), "max |dev| %", 100.0, "check")
      for p, v in ((3, "71.1/64.1/52.6 N"), (5, "161.4/147.2/122.8 N"), (7, "257.0/236.9/199.9 N"))],
    *[Target(f"J1-T4-{p}bar", f"J1 Table 4 (MRE annular mass flow, {p} bar)", "2602-2612", "theoretical",
             f"{p} bar abs, one bottom injector, e 20/40/60 %, 10 krpm, 0 V, h0 25 um", f"{v} (1e-5 kg/s)",
             None, 0.05, "5 % (as Table 3)", (f"j1_t4_{p}bar",), "max |dev| %", 100.0, "check")
      for p, v in ((3, "3.43/1.55/0.51"), (5, "10.2/4.64/1.52"), (7, "20.6/9.29/3.04"))],
    Target("J1-T5", "J1 Table 5 / eq. 13 (Cd(Pinj)-corrected MRE vs CFD flows)", "2624-2660, 2740-2741", "theoretical",
           "3/5/7 bar abs, one bottom injector, e 20/40/60 %, 10 krpm, h0 25 um", "differences 'almost under 5 %' (max 4.23 %)",
           None, 0.05, "5 %: J1's own words ('kept under 5 %', line 2741)", ("j1_t5_max",), "max |dev| %", 100.0, "check"),
    Target("J1-F17", "J1 Fig. 17 (journal position at 0 rpm vs supply pressure)", "2650-2679", "measured",
           "0 rpm, 3-8 bar abs, one bottom injector, Cd 0.0097", "position rises monotonically with pressure",
           0.0, None, "sign only: the curve's values are not in the text", ("fig17_min_step_um",), "min step um", 1.0),
    Target("Fig3.3-max", "thesis Fig. 3.3 / eq. 3.8 (Cd(e/h, u))", "1316-1351", "theoretical",
           "7 bar, e/h -0.5..0.5, 0/5/9 V", "Cd up to ~7e-5 (axis 0-7e-5)", 4.0e-5, 7.0e-5, _PLOT,
           ("cd_max",), "1e-5", 1e5, "check"),
    Target("Fig3.3-9V", "thesis Fig. 3.3 (9 V curve)", "1325-1344", "theoretical", "7 bar, 9 V",
           "lowest curve, near 1e-5", 0.0, 2.0e-5, _PLOT, ("cd_min_9v",), "1e-5", 1e5, "check"),
    # ---------------------------------------------------------------- Fig. 4.1 (J1 Fig. 18)
    *[Target(f"Fig4.1-{p}bar", f"thesis Fig. 4.1 = J1 Fig. 18 ({p} bar)", "1672-1699, 2666-2685", "measured",
             f"{p} bar abs, ONE bottom injector (J1 line 2686), Cd 0.0097, 0 V, 200-4000 rpm",
             "position within the plot, -6..+8 um; model-experiment < 2 um", -6.0, 8.0, _PLOT,
             (f"fig41_{p}bar_min_um", f"fig41_{p}bar_max_um"), "um", 1.0)
      for p in (4, 6, 8)],
    Target("Fig4.1-order", "thesis Fig. 4.1 (ordering of the curves)", "1672-1699", "measured",
           "4 < 6 < 8 bar at every speed", "higher pressure, higher position", 0.0, None, "sign only",
           ("fig41_order",), "min gap um", 1.0),
    # ---------------------------------------------------------------- Fig. 4.2 / J3 Fig. 6, 5 V
    Target("Fig4.2-fB", "thesis Fig. 4.2a = J3 Fig. 6a (backward)", "1700-1737, 3953-3966", "measured",
           f"{FOUR_7}, 5 V, 2-5 krpm", "120-155 Hz (plot)", 120.0, 155.0, _PLOT,
           ("m7_5v_fb_min", "m7_5v_fb_max"), "Hz", 1.0, "train"),
    Target("Fig4.2-fF", "thesis Fig. 4.2a = J3 Fig. 6a (forward)", "1700-1737", "measured",
           f"{FOUR_7}, 5 V, 2-5 krpm", "120-155 Hz (plot)", 120.0, 155.0, _PLOT,
           ("m7_5v_ff_min", "m7_5v_ff_max"), "Hz", 1.0, "train"),
    Target("Fig4.2-zB", "thesis Fig. 4.2b (backward damping)", "1700-1737", "measured",
           f"{FOUR_7}, 5 V, 2-5 krpm", "0.01-0.07 (plot)", 0.01, 0.07, _PLOT,
           ("m7_5v_zb_min", "m7_5v_zb_max"), "-", 1.0, "train"),
    Target("Fig4.2-zF", "thesis Fig. 4.2b (forward damping)", "1700-1737", "measured",
           f"{FOUR_7}, 5 V, 2-5 krpm", "0.01-0.07 (plot)", 0.01, 0.07, _PLOT,
           ("m7_5v_zf_min", "m7_5v_zf_max"), "-", 1.0, "train"),
    # ---------------------------------------------------------------- J2 Figs. 9-10
    Target("J2-F9-B-0V", "J2 Fig. 9 (four injectors, backward; panel (a) right, see note)", "3220-3245, 3398-3443",
           "measured", f"{FOUR_7}, 0 V, 2-5 krpm", "about 122-134 Hz (issue 8's reading)", 122.0, 134.0,
           "the identified curve's span as read by issue 8 (axis 118-134 Hz)", ("m7_0v_fb_min", "m7_0v_fb_max"),
           "Hz", 1.0, "train"),
    Target("J2-F9-F-0V", "J2 Fig. 9 (four injectors, forward; panel (a) left)", "3220-3245", "measured",
           f"{FOUR_7}, 0 V, 2-5 krpm", "135-150 Hz (issue 8's reading)", 135.0, 150.0,
           "as above (axis 125-150 Hz)", ("m7_0v_ff_min", "m7_0v_ff_max"), "Hz", 1.0, "train"),
    Target("J2-F10-z-0V", "J2 Fig. 10 (four injectors, damping; panel (a))", "3271-3293", "measured",
           f"{FOUR_7}, 0 V, 2-5 krpm", "0.005-0.06 (axes)", 0.005, 0.06, _PLOT, ("m7_0v_z_min", "m7_0v_z_max"),
           "-", 1.0, "train"),
    Target("J2-caseA-fB", "J2 Fig. 9 (one bottom injector, backward; panel (b) right)", "3246-3265", "measured",
           "7 bar abs, ONE bottom injector, 4-7 V (5 V here), 2-5 krpm", "35-75 Hz (axes)", 35.0, 75.0, _PLOT,
           ("one_fb_min", "one_fb_max"), "Hz", 1.0),
    Target("J2-caseA-fF", "J2 Fig. 9 (one bottom injector, forward; panel (b) left)", "3246-3265", "measured",
           "7 bar abs, ONE bottom injector, 5 V, 2-5 krpm", "105-120 Hz (axes)", 105.0, 120.0, _PLOT,
           ("one_ff_min", "one_ff_max"), "Hz", 1.0),
    Target("J2-caseA-zB", "J2 Fig. 10 (one bottom injector, backward damping; panel (b) right)", "3295-3312",
           "measured", "7 bar abs, ONE bottom injector, 5 V, 2-5 krpm", "0.4-1.0 (axes)", 0.4, 1.0, _PLOT,
           ("one_zb_min", "one_zb_max"), "-", 1.0),
    Target("J2-one-vs-four", "thesis sec. 4.1 / J2 abstract and conclusions", "1763-1766, 2810-2812, 2029-2030",
           "measured", "7 bar abs, 5 V, 3 krpm: first-mode damping ratio, one bottom injector / four",
           "'increased ten-fold', 'by 10 times'", 7.1, 14.1,
           "'about ten': closer to 10 than to 5 or 20 on the 1-2-5 series (geometric midpoints 7.1, 14.1)",
           ("one_vs_four_zeta1",), "x", 1.0),
    Target("trend-fF-volt", "thesis sec. 4.1 / J2 Fig. 9 (forward frequency vs voltage)", "1747-1751, 3398-3405",
           "measured", f"{FOUR_7}, 3 krpm, 0/5/7 V", "falls as the voltage rises", 0.0, None, "sign only",
           ("trend_ff_drop_hz",), "min drop Hz", 1.0),
    Target("trend-z-volt", "thesis sec. 4.1 / J2 Fig. 10 (damping vs voltage, four injectors)", "1768-1775, 3433-3441",
           "measured", f"{FOUR_7}, 3 krpm, 0/5/7 V", "rises with voltage", 0.0, None, "sign only",
           ("trend_z1_rise",), "min rise", 1.0),
    Target("J2-w1", "J2 'w1 = 120 Hz' (theoretical, appendix)", "3124-3128", "theoretical",
           f"{FOUR_7}, 0 V, 3 krpm (J2's example case, line 3400; J2 states none)", "120 Hz", 114.0, 126.0, _F5,
           ("j2_w1",), "Hz", 1.0),
    Target("J2-w2", "J2 'w2 = 140 Hz' (theoretical)", "3124-3128", "theoretical", f"{FOUR_7}, 0 V, 3 krpm",
           "140 Hz", 133.0, 147.0, _F5, ("j2_w2",), "Hz", 1.0),
    Target("J2-w3", "J2 'w3 = 269 Hz' (theoretical)", "3124-3128", "theoretical", f"{FOUR_7}, 0 V, 3 krpm",
           "269 Hz", 255.6, 282.5, _F5, ("j2_w3",), "Hz", 1.0),
    Target("J2-w4", "J2 'w4 = 290 Hz' (theoretical)", "3124-3128", "theoretical", f"{FOUR_7}, 0 V, 3 krpm",
           "290 Hz", 275.5, 304.5, _F5, ("j2_w4",), "Hz", 1.0),
    Target("J1-759", "J1 'first bending natural frequency of the shaft-disc 759 Hz'", "2336-2337", "theoretical",
           "shaft + disc, both bearing seats pinned (rotor.yaml's reading)", "759 Hz", 721.0, 797.0, _F5,
           ("bending_hz",), "Hz", 1.0, "check"),
    # ---------------------------------------------------------------- J3 B*
    Target("J3-Bxx", "J3 sec. 4.3 / Fig. 7 (quasi-static test)", "3975-3995", "measured",
           "7 bar abs, 0 rpm, u = 5 V", "Bxx = 17 N/V (printed 'N/m')", 12.75, 21.25,
           "25 %: a slope read off a few quasi-static points, no uncertainty given", ("bxx",), "N/V", 1.0, "train"),
    Target("J3-Byy", "J3 sec. 4.3 / Fig. 7", "3975-3995", "measured", "7 bar abs, 0 rpm, u = 5 V",
           "Byy = 13 N/V", 9.75, 16.25, "25 % (as Bxx)", ("byy",), "N/V", 1.0, "train"),
    Target("J3-Bcross", "J3 sec. 4.3 (Bxy 1.5, Byx 0.39 N/V)", "3990-3995", "measured", "7 bar abs, 0 rpm, 5 V",
           "'direct terms significantly higher than the cross terms' (|cross|/direct 0.09, 0.03)", None, 0.15,
           "cross/direct below 0.15: J3's largest ratio 0.088 with the 25 % direct-term tolerance, rounded up",
           ("bcross_ratio",), "-", 1.0, "check"),
    # ---------------------------------------------------------------- J4 open loop
    Target("J4-crit-B", "J4 sec. 4 / Fig. 9, thesis Fig. 4.6 (first critical speed)", "4597, 1910-1913", "measured",
           f"{J4OP}, run-up", "between 7,000 and 8,000 rpm", 7000.0, 8000.0, "the stated range",
           ("crit_b_rpm",), "rpm", 1.0, "train"),
    Target("J4-crit-F", "J4 sec. 4 / Fig. 9 (second critical speed)", "4597, 1910-1913", "measured",
           f"{J4OP}, run-up", "between 7,000 and 8,000 rpm", 7000.0, 8000.0, "the stated range",
           ("crit_f_rpm",), "rpm", 1.0, "train"),
    Target("J4-F12-130", "J4 Fig. 12 (11,000 rpm, controller off)", "4790-4794", "measured", f"{J4OP}, 11,000 rpm",
           "130 Hz", 123.5, 136.5, _F5, ("f11_b_hz",), "Hz", 1.0),
    Target("J4-F12-150", "J4 Fig. 12 (11,000 rpm, controller off)", "4790-4794", "measured", f"{J4OP}, 11,000 rpm",
           "150 Hz", 142.5, 157.5, _F5, ("f11_f_hz",), "Hz", 1.0),
    # ---------------------------------------------------------------- J3 P control
    Target("J3-P-peak", "J3 Figs. 13-14 / thesis Figs. 4.4-4.5 (horizontal FRF)", "1812-1869, 4017-4025", "measured",
           "7 bar abs, 5 V, 2,000 rpm, P: Kp 0, 0.5, 1, 1.5, 2e5 V/m (J3 sign)", "peak falls as Kp rises", 0.0, None,
           "sign only (every step lowers the peak)", ("j3_peak_min_drop",), "min drop / open", 1.0),
    Target("J3-P-freq", "J3 Fig. 9 / thesis sec. 4.2 (natural frequency vs Kp)", "1861-1869, 4013-4016", "measured",
           "as J3-P-peak", "frequency falls as Kp rises ('softening')", 0.0, None, "sign only",
           ("j3_freq_min_drop_hz",), "min drop Hz", 1.0),
    Target("J3-P-open", "thesis Fig. 4.4 (open-loop horizontal FRF)", "1824-1855", "theoretical",
           "7 bar abs, 5 V, 2,000 rpm, no control", "peak within the plot's 0.005-0.04 mm/N", 0.005, 0.04, _PLOT,
           ("j3_peak_open_mm_per_n",), "mm/N", 1.0),
    Target("J3-Kp-neg", "J3 Fig. 12 (Kp = -2e5 V/m)", "4011-4017", "measured",
           "7 bar abs, 5 V, 2,000 rpm, P at J3's -2e5 V/m (agb +2e5, stiffening)", "unstable: grows until saturation",
           1.0, None, "a closed-loop pole grows faster than 1 1/s (studies.GROWTH_FLOOR: slower drifts of the "
           "undamped FE shaft modes are not resolved)", ("j3_minus2e5_growth",), "Re s 1/s", 1.0),
    # ---------------------------------------------------------------- J4 control design
    Target("J4-RL-Kp", "J4 Fig. 4 / thesis Fig. 3.5 root locus (Kp 0..-4e6 V/m)", "4416-4428, 1597-1611",
           "theoretical", f"{J4OP}, 8,000 rpm, design model, Kd = 0",
           "Kp makes the system 'softer and more stable' over the plotted range", 1.0, None,
           "the whole plotted Kp range stays stable (fraction of the sweep = 1)", ("rl_kp_stable_fraction",), "-", 1.0),
    Target("J4-RL-Kd", "J4 Fig. 4 (Kd 0..250 V s/m)", "4426-4427", "theoretical", f"{J4OP}, 8,000 rpm, Kp = 0",
           "'Kd produces a more stable system for the two roots'", 0.0, None, "sign only: every Kd step adds damping",
           ("rl_kd_min_dzeta",), "min dzeta", 1.0),
    Target("J4-RL-soft", "J4 Fig. 4 (small Kp)", "4424-4425", "theoretical", f"{J4OP}, 8,000 rpm, Kp 0 -> -0.1e6",
           "'softer (smaller imaginary part)'", 0.0, None, "sign only", ("rl_kp_softens_hz",), "min drop Hz", 1.0),
    Target("J4-zeta-PID", "J4 conclusions ('more than 6 times')", "4800-4802", "measured",
           f"{J4OP}, 7,000 rpm (under-critical), PID of J4 eq. 20 as printed", "damping ratios grow > 6x", 6.0, None,
           "6 exactly (first two dominant modes, each)", ("zeta_ratio_pid_7k",), "x", 1.0),
    Target("J4-zeta-LQR", "J4 conclusions", "4800-4802", "measured",
           f"{J4OP}, 7,000 rpm, state feedback (J4 eqs. 21-29)", "damping ratios grow > 6x", 6.0, None,
           "6 exactly", ("zeta_ratio_lqr_7k",), "x", 1.0),
    Target("J4-1X-PID", "J4 Fig. 7 (7,000 rpm)", "4572-4580", "measured", f"{J4OP}, 7,000 rpm steady, PID",
           "1X amplitude falls by more than 50 %", 0.5, None, "50 % exactly", ("x1_reduction_pid",), "%", 100.0),
    Target("J4-1X-LQR", "J4 Fig. 7 (7,000 rpm)", "4572-4580", "measured", f"{J4OP}, 7,000 rpm steady, SF",
           "1X amplitude falls by more than 50 %", 0.5, None, "50 % exactly", ("x1_reduction_lqr",), "%", 100.0),
    Target("J4-F6-PID-X", "J4 Fig. 6 (0 rpm FRF, vertical)", "4560-4571", "measured", f"{J4OP}, 0 rpm, PID",
           "'both control strategies effectively and significantly increase the damping'", None, 1.0,
           "closed-loop peak below open loop (the figure's values are not in the text)",
           ("fig6_pid_x_ratio",), "peak ratio", 1.0),
    Target("J4-F6-PID-Y", "J4 Fig. 6 (0 rpm FRF, horizontal)", "4560-4571", "measured", f"{J4OP}, 0 rpm, PID",
           "as above", None, 1.0, "as above", ("fig6_pid_y_ratio",), "peak ratio", 1.0),
    Target("J4-F6-LQR-X", "J4 Fig. 6 (vertical)", "4560-4571", "measured", f"{J4OP}, 0 rpm, SF", "as above",
           None, 1.0, "as above", ("fig6_lqr_x_ratio",), "peak ratio", 1.0),
    Target("J4-F6-LQR-Y", "J4 Fig. 6 (horizontal)", "4560-4571", "measured", f"{J4OP}, 0 rpm, SF", "as above",
           None, 1.0, "as above", ("fig6_lqr_y_ratio",), "peak ratio", 1.0),
    Target("J4-F9-off", "J4 Fig. 9 / thesis Fig. 4.6 (no control)", "4597-4598, 4769-4771, 1910-1913", "measured",
           f"{J4OP}, run-up 1,000-11,000 rpm, unbalance of plant.yaml (assumed 3 g mm)",
           "exceeds the 20 um displacement limit in 7,000-8,000 rpm", 20.0, None,
           "the plotted limit (J4 Fig. 9); depends on the assumed unbalance", ("runup_off_peak_um",), "um", 1.0),
    Target("J4-F9-PID", "J4 Fig. 9 (PID)", "4772-4776", "measured", f"{J4OP}, run-up, PID",
           "critical speeds crossed safely: below the 20 um limit", None, 20.0, "the plotted limit",
           ("runup_pid_peak_um",), "um", 1.0),
    Target("J4-F9-LQR", "J4 Fig. 9 (SF)", "4772-4776", "measured", f"{J4OP}, run-up, SF",
           "below the 20 um limit", None, 20.0, "the plotted limit", ("runup_lqr_peak_um",), "um", 1.0),
    Target("J4-PID-stable", "J4 Figs. 6-9 (the rig ran J4's PID at 0 rpm and through the run-up)",
           "4560-4580, 4772-4776", "measured", f"{J4OP}, 0 and 7,000 rpm, PID of J4 eq. 20 as printed",
           "stable (measured with it: FRF, 7,000 rpm, run-up)", None, 1.0,
           "growth rate (largest Re s of the moved poles of the sampled loop, the integral's slow drift set aside) "
           "below 1 1/s (studies.GROWTH_FLOOR)", ("pid_growth",), "Re s 1/s", 1.0, "post-fit"),
    Target("J4-LQR-stable", "J4 Figs. 6-9 (state feedback ran on the rig)", "4560-4580, 4772-4776", "measured",
           f"{J4OP}, 0 and 7,000 rpm, J4 eqs. 21-29 (observer of controller.yaml)", "stable", None, 1.0,
           "as J4-PID-stable", ("lqr_growth",), "Re s 1/s", 1.0, "post-fit"),
    # ------------------------------------------ NOT THESIS: pid_retuned (controller.yaml) against J4's claims
    *[Target(f"RT-{tid}", f"NOT THE THESIS' GAINS: pid_retuned vs {src}", where, "measured", f"{J4OP}, {op}, pid_retuned",
             thesis, lo, hi, tol, qk, unit, scale, "retuned")
      for tid, src, where, op, thesis, lo, hi, tol, qk, unit, scale in (
          ("stable", "J4 Figs. 6-9", "4560-4580", "0 and 7,000 rpm", "stable", None, 1.0, "as J4-PID-stable",
           ("pid_retuned_growth",), "Re s 1/s", 1.0),
          ("zeta", "J4 conclusions", "4800-4802", "7,000 rpm", "damping ratios grow > 6x", 6.0, None, "6 exactly",
           ("zeta_ratio_pid_retuned_7k",), "x", 1.0),
          ("1X", "J4 Fig. 7", "4572-4580", "7,000 rpm steady", "1X falls by more than 50 %", 0.5, None,
           "50 % exactly", ("x1_reduction_pid_retuned",), "%", 100.0),
          ("F6-X", "J4 Fig. 6", "4560-4571", "0 rpm", "closed-loop peak below open loop", None, 1.0, "as J4-F6-PID-X",
           ("fig6_pid_retuned_x_ratio",), "peak ratio", 1.0),
          ("F6-Y", "J4 Fig. 6", "4560-4571", "0 rpm", "closed-loop peak below open loop", None, 1.0, "as J4-F6-PID-Y",
           ("fig6_pid_retuned_y_ratio",), "peak ratio", 1.0),
          ("F9", "J4 Fig. 9", "4772-4776", "run-up 1,000-11,000 rpm", "below the 20 um limit", None, 20.0,
           "the plotted limit", ("runup_pid_retuned_peak_um",), "um", 1.0))],
    # ---------------------------------------------------------------- valve
    Target("Fig2.9-open", "thesis sec. 2.2.4.2 / Fig. 2.9 (open loop)", "1012-1020", "measured",
           "staircase 0-10-0 V", "equilibrium position changes ~15 % (hysteresis)", 13.0, 17.0,
           "'approximately 15 %': +-2 percentage points (the figure's resolution)", ("hyst_ol_pct",), "% travel",
           1.0, "check"),
    Target("Fig2.9-PD", "thesis Fig. 2.9 (local PD loop)", "1024-1026", "measured", "staircase, PD loop",
           "'hysteresis effect has been eliminated'", None, 2.0,
           "below 2 % of travel (not visible at the figure's resolution)", ("hyst_cl_pct",), "% travel", 1.0, "check"),
]


def by_id() -> dict[str, Target]:
    return {t.id: t for t in TARGETS}

# Active bearing controllers (agb_controller).
#
# Sign convention used everywhere in agb (the thesis' own, J3/J4):
#   error e = reference - measurement (disc X, Y [m]; +X down, along gravity),
#   output u = differential valve voltage [V] (ux: vertical pair, uy: horizontal),
#   ux > 0 closes the bottom injector and opens the top one, so the film pushes
#   the journal toward +X: dF/du has POSITIVE direct terms (J3: Bxx 17, Byy 13 N/V).
# The controller force is F = B* u, with u = Kp e = -Kp y, so
#   Kp < 0 : F = +B* |Kp| y, a negative stiffness: the "softening of the gas
#            film" that J3 and J4 report as what lowers the natural frequencies
#            and (through the film's dynamics) adds damping,
#   Kd > 0 : F = -B* Kd dy/dt, damping ("Kd produces a more stable system", J4).
# J4 prints KpX = -0.18e6, KdX = +10 with exactly these effects: J4's gains
# hold here AS PRINTED.
# J3 prints positive Kp (0.5e5 ... 2e5 V/m: more damping, lower frequencies;
# -2e5 V/m unstable): J3's error is measurement - reference, so J3's Kp is
# NEGATED here (J3's +1e5 V/m is -1e5 V/m in agb).
# Seen and left alone: J4's KiX = KiY = -7e2 V/(m s) has the sign of Kp, so on a
# quasi-static actuator it integrates toward larger offsets (a real pole near
# +B* |Ki| / k_film, about +0.01 1/s: invisible in seconds-long runs).
mode: pid                 # off | p | pid | lqr | pid_retuned (not the thesis' gains, see below) | lqr_scheduled
sample_time: 2.0e-4       # [s] {(0, inf): a sample time} Ts = 0.2 ms, dSPACE DS1104 (J4 sec. 3)
output_limit: 5.0         # [V] {(0, 5]: the bias 5 V +/- the output stays in the 0-10 V piezo range (thesis sec. 2.2.4)} |ux|, |uy| <= 5 V: the 5 V bias +/- 5 V spans the 0-10 V piezo range (thesis sec. 2.2.4)
watchdog: 0.05            # [s] {[0.001, 60]: 5 samples at 5 kHz at least; a fault noticed after more than a minute is not watched (chosen)} wall time without a measurement before the status reports the watchdog (assumed)
reference: [0.0, 0.0]     # [m] {[-1e-3, 1e-3]: inside measurement_range} disc position set-point relative to static equilibrium
# [m] {(0, inf): a distance} largest |error| the controllers accept; a larger or non-finite one is a sensor
# fault: rejected (counted), the output held, the state untouched. The journal touches
# down at the 36 um clearance and the overhung disc moves a few times that at most;
# 1 mm (~28 clearances) is no physical motion and within eddy-current probe ranges
# (typically 1-2 mm; the thesis does not give its probes' range: assumed). Same bound
# as identification.yaml record.max_displacement
measurement_range: 1.0e-3

p:
  kp: [-1.0e5, -1.0e5]    # [V/m] {[-1e7, 1e7]: 30x any kp here (0.34e6): only a slip (a missing exponent, a factor 1e3) is refused} J3 swept 0.5e5 ... 2.0e5 V/m at 2,000 rpm (J3 sign); a mid value, negated (see above)
  cutoff: 10000.0         # [Hz] {(0, inf): a filter bandwidth} first-order low-pass on the output, J3: N = 10,000 Hz

pid:
  kp: [-0.18e6, -0.34e6]  # [V/m] {[-1e7, 1e7]: 30x any kp here (0.34e6): only a slip (a missing exponent, a factor 1e3) is refused} J4 eq. 20: KpX, KpY, as printed
  ki: [-7.0e2, -7.0e2]    # [V/(m s)] {[-1e6, 1e6]: 1,000x any ki here (700): only a slip is refused} J4 eq. 20: KiX = KiY, as printed
  kd: [10.0, 20.0]        # [V s/m] {[-1e4, 1e4]: 80x any kd here (125): only a slip is refused} J4 eq. 20: KdX, KdY, as printed
  derivative_cutoff: 10000.0  # [Hz] {(0, inf): a filter bandwidth} filter on the derivative, same N as J3 (J4 is silent; assumed)

pid_retuned:
  # NOT THE THESIS' GAINS (mode `pid_retuned`). J4's PID (section `pid`) on the calibrated rig
  # model (config/calibration.yaml `fitted`: at 4 bar the journal sees B* ~ 9.0 / 8.4 N/V through the
  # housing and K ~ 3.5 / 2.9 MN/m at 125 Hz): KpY B*yy = 0.34e6 x 8.4 = 2.86 MN/m is the whole horizontal
  # stiffness, the loop diverges statically (real pole +183 1/s at 7,000 rpm, +286 1/s at 0 rpm) and uy
  # saturates at +5 V. Retuned on the same calibrated full model (148 states, ZOH at Ts, the discrete law
  # of pid.py) by gain margins, both channels alike, Ki kept at J4's value:
  #  * Kp: static divergence (a real closed-loop pole crossing 0) first at Kp = -2.48e5 V/m (Y) / -2.70e5 (X)
  #    over 0-12 krpm; gain margin 2.5: Kp = -1.0e5 V/m;
  #  * Kd: with that Kp the first oscillating instability (modes below 1.2 kHz) is the forward span-bending
  #    mode (~278 Hz, sensor at the disc near its node, actuator at the journal: non-collocated) at
  #    Kd = 254 V s/m (12 krpm); gain margin 2: Kd = 125 V s/m.
  #  Result (`agb validate`, rows RT-*): 7 krpm first pair 93 / 108 Hz, zeta 0.27 / 0.33 (x4.3 / x6.0 over
  #  the open loop's 0.063 / 0.055), 1X amplitude -66 % without saturating. Not tuned on any scoreboard row.
  kp: [-1.0e5, -1.0e5]      # [V/m] {[-1e7, 1e7]: 30x any kp here (0.34e6): only a slip (a missing exponent, a factor 1e3) is refused} see above (J4: -0.18e6 / -0.34e6)
  ki: [-7.0e2, -7.0e2]      # [V/(m s)] {[-1e6, 1e6]: 1,000x any ki here (700): only a slip is refused} J4 eq. 20, unchanged
  kd: [125.0, 125.0]        # [V s/m] {[-1e4, 1e4]: 80x any kd here (125): only a slip is refused} see above (J4: 10 / 20)
  derivative_cutoff: 10000.0  # [Hz] {(0, inf): a filter bandwidth} as pid

lqr:
  # State feedback with integral action and observer (J4 eqs. 21-29,
  # agb_controller/lqr.py; design model: agb_controller/design_model.py).
  # Designed ONCE at the operating point below and applied at all speeds (J4 sec. 4).
  # The operating point's injection pressure and bias voltage are the simulated
  # plant's: plant.yaml fe_linear.bearing_overrides over bearing.yaml (J4: 4 bar,
  # u0 = 5 V on all four piezos), so the design matches the plant.
  design_speed_rpm: 8000.0  # [rpm] {[0, inf): a speed} J4 sec. 3.1: "between the two critical speeds"
  plant_overrides: []       # KEY=VALUE overrides of plant.yaml for the design model only (default: none)
  n_states: 8               # [-] {[2, inf): one complex pair of modes at least} J4: pseudo-modal reduction keeping the first 8 eigenvalues (4 complex pairs)
  # J4 eq. 28 diagonal, on [eta1..eta4, deta1..deta4, zi_x, zi_y] (agb's reading: the
  # first two entries weigh the disc displacements of the first two modes, backward
  # and forward; the last two the error integrals)
  r1: [3900.0, 2500.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 25.0, 25.0]   # [-] {[0, inf): the diagonal of a positive semi-definite Q} J4 eq. 28
  r2: [1.0, 1.0]            # [1/V^2] {(0, inf): the diagonal of a positive definite R} J4 eq. 29: R2 = I2 (on u [V])
  # [m] {(0, inf): a length} unit of the states R1 weighs (Q = R1 / state_unit^2). J4 prints bare numbers and does
  # not state its state units. Calibrated rig (config/calibration.yaml `fitted`), regulator poles
  # on the 8 krpm design model: on SI states (1 m) the weights do nothing (first-mode damping
  # 0.062 -> 0.062); 1 mm gives x2.1; 0.1 mm (chosen) gives first/second-mode damping x7.7 / x10.7
  # (J4: "more than six times"; the sampled full loop at 7,000 rpm, scoreboard J4-zeta-LQR: x6.7 on the
  # dominant pair at 149 / 153 Hz, zeta 0.42 / 0.41, a second pair at 35 / 42 Hz, zeta 0.80, responds
  # within 12 % as much: which of the two the row takes is sensitive to round-off, x12.9 with the other),
  # |K| up to 5.3e5 V/m (the size of J4's PID gains), the regulator's fastest pole |Re s| ~ 670 1/s.
  # Smaller units stiffen the modes (20 um: x0.8 on mode 1). (First calibration, set `previous`:
  # x5.9 / x16 with 0.1 mm.)
  state_unit: 1.0e-4
  # z-plane observer poles, J4 sec. 3.1.2 (Ts = 0.2 ms: s = ln(z)/Ts = -5,250 ... -5,970 1/s)
  observer_poles: [0.304, 0.303, 0.305, 0.306, 0.31, 0.33, 0.34, 0.35]   # [-] {(-1, 1): inside the unit circle: a stable observer} J4 sec. 3.1.2
  # [-] {(0, inf): a factor on the poles' distance from the origin in the s-plane} s-plane scaling of observer_poles actually placed: z = observer_poles ** observer_speed
  # (1.0 = J4 as printed). agb deviates. On the calibrated rig (housing DOFs, 148 states) J4's poles
  # (observer bandwidth ~950 Hz) make the full loop UNSTABLE at every speed, Re s +635 ... +962 1/s at
  # 950-1,170 Hz: the 8-state observer spills over into the 922 / 984 Hz pair and the housing pair
  # (451 / 527 Hz) that J4's 8 eigenvalues leave out (rigid housing, set `previous`: +70 ... +86 1/s
  # at 2.43 kHz). 0.5: +0.38 1/s at 1.64 kHz (3,000 rpm; 0.4: +0.22), the nearly undamped shaft mode
  # (zeta ~ 5e-4, no structural damping in rotor.yaml); 0.3 places them at z = 0.70 ... 0.73 (s = -1,790
  # ... -1,575 1/s, 2.4x faster than the regulator) and the full loop is stable over 0-12,000 rpm
  # (largest Re s -0.04 1/s, that shaft mode), also without structural damping.
  observer_speed: 0.3

lqr_scheduled:
  # Gain-scheduled LQR over the measured speed (issue 14, agb_controller/scheduled_lqr.py). NOT in the
  # thesis: J4 designs once at 8,000 rpm and names the film's speed dependence as a main model error.
  # At each speed below the design of section `lqr` (same design model, J4's R1/R2, state_unit,
  # observer poles and observer_speed) with the design speed changed and three changes (design_valves,
  # synchronous_weight/bandwidth, integral_weight; false / 0 / 25 give exactly section `lqr`'s design at
  # each speed); the compensator (F, G, C, K, Ki, L) is interpolated linearly in speed in sign-aligned
  # modal coordinates, clamped outside the grid.
  # Grid: the plant's speed range 0-12,000 rpm (plant.yaml fe_linear.max_rpm, the rig's top speed),
  # 1,000 rpm apart (chosen: the gains change smoothly with speed on the calibrated rig; the closed loop
  # with the valves is checked at every 250 rpm, tests/agb_controller/test_margins.py).
  speeds_rpm: [0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0, 8000.0, 9000.0, 10000.0, 11000.0, 12000.0]   # [rpm] {[0, inf): speeds} the grid above
  # [-] NOT in the thesis (J4 and thesis sec. 3.2 neglect the piezo dynamics). The valves' small-signal
  # dynamics (local PD loop + strain gauge's one-sample delay, margins.valve_state_space, at the stack's
  # slope after a reversal, 0.605 V/V: micron orbits are minor loops) in the design model, as the plant
  # has them: 4 states run open loop in the observer. Measured (docs/notes/issue-14.md, one design point
  # at 10,000 rpm, J4's weights): first-pair damping 0.31 -> 0.41, 1X response / off 1.17 -> 1.08.
  design_valves: true
  # [-] {[0, inf): a diagonal entry of a positive semi-definite Q, R1's units} NOT in the thesis.
  # Weight of the disc's synchronous (1X) forward whirl at the design speed (0: none) (scheduled_lqr.py: a forward-whirl band filter at Omega, unit gain there).
  # Why: with J4's cost alone the steady 1X response after the critical speeds rises above the
  # uncontrolled rotor (|S(i Omega)| > 1: 1.11-1.35 x at 10-12 krpm), the issue's must-show. The scale
  # is J4's: 5 x J4's first-mode displacement weight (3900): the 1-2-5 steps x 1 / 2 / 5 give 1X / off at
  # 12,000 rpm, the worst speed past the criticals, 1.30 / 1.16 / 0.95 (with the bandwidth and integral
  # weight below); x 5 is the smallest step below 1. The settings together were chosen on the nominal
  # calibrated linear loop with the valves AND its uncertainty box at 12,000 rpm (docs/notes/issue-14.md
  # "Session 2026-12-18 (2)", the trade-off table): the stronger 1X designs measured lose the
  # low-frequency margin where the film is softer and the valve law steeper (first candidate, 5 x with
  # J4's integral weight and a +-20 % band: 0.86 x off at 12 krpm but unstable in 11 % of the box's
  # corners).
  synchronous_weight: 19500.0
  # [1/s] {(0, inf): a decay rate} NOT in the thesis. Decay rate sigma_w of the synchronous filter (pole radius exp(-sigma_w Ts)),
  # the same at every speed: the 1X estimate settles in 1/sigma_w = 5.3 ms everywhere (the run-up's
  # 4,000 rpm/s moves the 1X by 0.35 Hz in that time) and the band is +-sigma_w / 2 pi = +-30 Hz about
  # the 1X. 188 1/s = 0.15 x the top speed's 1,257 rad/s, i.e. a relative band (pole damping) of 0.15 at
  # 12,000 rpm, 0.18 at 10,000, 0.6 at 3,000 rpm. Why this shape: narrower bands cost less margin elsewhere
  # (the waterbed's area), and at top speed the filter's pole (damped by the loop to ~2 x its own) is
  # past the first band; at low speed a narrow band's pole sits lightly damped on the integral-regulator
  # pair (45-60 Hz): measured with a relative band fixed at 0.15 at all speeds, first-pair damping 0.19 at
  # 2,750-3,000 rpm (a weight switched on at 4,000 or 5,000 rpm, or falling as Omega^2, gives 0.18-0.20
  # between design points); relative 0.05 / 0.1 at 9,000-10,000 rpm give 0.10 / 0.19-0.23.
  synchronous_bandwidth: 188.0
  # [-] {[0, inf): a diagonal entry of a positive semi-definite Q, R1's units} NOT in the thesis: both
  # error-integral weights of the scheduled design (J4's R1: 25, 25,
  # section lqr). 4 x J4's: at 12,000 rpm with a 20 % softer film and a steeper valve law (one Monte Carlo
  # sample of the box) J4's 25 leaves the integral-regulator pair (45-60 Hz) at zeta 0.14; 100 gives 0.22
  # (disk margin 0.17 -> 0.38) and the nominal disk margin 0.57 -> 0.76; 250 puts 1X / off above 1 again
  # (1.08 at 12 krpm) and, with a +-15 % band, destabilises the loop at the steepest stack slope (674 Hz).
  integral_weight: 100.0

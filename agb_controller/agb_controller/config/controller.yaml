# Active bearing controllers (agb_controller).
#
# Sign convention used everywhere in agb:
#   error e = reference - measurement (disc X, Y [m]; +X down, along gravity),
#   output u = differential valve voltage [V] (ux: vertical pair, uy: horizontal),
#   ux > 0 opens the bottom injector and closes the top one, which pushes the
#   journal toward -X (up): dF/du has NEGATIVE direct terms (B*xx, B*yy < 0).
# With e = r - y the controller force is F = B* Kp e = -B* Kp y, so
#   Kp > 0 : F = +|B*| Kp y, a negative stiffness: the "softening of the gas
#            film" that J3 and J4 (sec. 4) report as what adds damping,
#   Kd < 0 : F = -|B*| |Kd| dy/dt, damping.
# J3 prints positive Kp (0.5e5 ... 2e5 V/m, more damping, lower frequencies;
# -2e5 V/m unstable): J3's gains hold here AS PRINTED.
# J4 prints KpX = -0.18e6, KdX = +10 with "Kp makes the system softer" and
# "Kd more stable": J4's error has the opposite sign (or its actuator is
# wired the other way), so every J4 gain is NEGATED here (Kp, Ki and Kd).
mode: pid                 # off | p | pid  (lqr: not yet available)
sample_time: 2.0e-4       # [s] Ts = 0.2 ms, dSPACE DS1104 (J4 sec. 3)
output_limit: 5.0         # [V] |ux|, |uy| <= 5 V: the 5 V bias +/- 5 V spans the 0-10 V piezo range (thesis sec. 2.2.4)
watchdog: 0.05            # [s] wall time without a measurement before the status reports the watchdog (assumed)
reference: [0.0, 0.0]     # [m] disc position set-point relative to static equilibrium

p:
  kp: [1.0e5, 1.0e5]      # [V/m] J3 swept 0.5e5 ... 2.0e5 V/m at 2,000 rpm; a mid value, J3's sign holds here
  cutoff: 10000.0         # [Hz] first-order low-pass on the output, J3: N = 10,000 Hz

pid:
  kp: [0.18e6, 0.34e6]    # [V/m] J4 eq. 20: KpX = -0.18e6, KpY = -0.34e6, negated (see above)
  ki: [7.0e2, 7.0e2]      # [V/(m s)] J4 eq. 20: KiX = KiY = -7e2, negated
  kd: [-10.0, -20.0]      # [V s/m] J4 eq. 20: KdX = 10, KdY = 20, negated
  derivative_cutoff: 10000.0  # [Hz] filter on the derivative, same N as J3 (J4 is silent; assumed)

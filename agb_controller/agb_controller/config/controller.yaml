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
mode: pid                 # off | p | pid  (lqr: not yet available)
sample_time: 2.0e-4       # [s] Ts = 0.2 ms, dSPACE DS1104 (J4 sec. 3)
output_limit: 5.0         # [V] |ux|, |uy| <= 5 V: the 5 V bias +/- 5 V spans the 0-10 V piezo range (thesis sec. 2.2.4)
watchdog: 0.05            # [s] wall time without a measurement before the status reports the watchdog (assumed)
reference: [0.0, 0.0]     # [m] disc position set-point relative to static equilibrium

p:
  kp: [-1.0e5, -1.0e5]    # [V/m] J3 swept 0.5e5 ... 2.0e5 V/m at 2,000 rpm (J3 sign); a mid value, negated (see above)
  cutoff: 10000.0         # [Hz] first-order low-pass on the output, J3: N = 10,000 Hz

pid:
  kp: [-0.18e6, -0.34e6]  # [V/m] J4 eq. 20: KpX, KpY, as printed
  ki: [-7.0e2, -7.0e2]    # [V/(m s)] J4 eq. 20: KiX = KiY, as printed
  kd: [10.0, 20.0]        # [V s/m] J4 eq. 20: KdX, KdY, as printed
  derivative_cutoff: 10000.0  # [Hz] filter on the derivative, same N as J3 (J4 is silent; assumed)

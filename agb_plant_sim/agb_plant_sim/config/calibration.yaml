# Calibration of the rig model (issue 8): which parameter values of bearing.yaml,
# rotor.yaml, plant.yaml and valve.yaml the simulator uses. The files themselves hold the
# NOMINAL thesis values (Table 2.1, J1-J4); a calibration set is a list of KEY=VALUE
# overrides per file, applied by agb_common.params.load() (hook: agb_plant_sim.calibration) before any user override,
# so the plant, the controller design model and the identification experiment all see
# the same values. Select a set with `agb ... --set calibration=NAME`, the environment
# variable AGB_CALIBRATION=NAME, or `active` below.
#
# How `fitted` was obtained: `agb validate calibrate --model valve_housing_h0_nominal`
# (agb_tools/validation/calibrate.py), bounded weighted least squares on the 11 TRAINING rows
# of the scoreboard (agb_tools/validation/targets.py); the held-out rows were fixed before
# any fit and are only evaluated (`agb validate --calibrations nominal,previous,housing,fitted`).
# Intervals, correlations and residuals below and in the note of issue 8.
active: fitted

sets:
  nominal:
    # The thesis' own model: nominal radial clearance 25 um (thesis Tab. 2.1, J1-J4),
    # rigidly mounted bearing (thesis §3.2.2: "perfectly rigid ball bearing", the gas
    # bearing's housing is not modelled).
    overrides: {}
  previous:
    # The model before issue 8: one parameter, the effective clearance 36 um, fitted on one
    # target (J4's measured critical speeds 7,000-8,000 rpm at 4 bar); rigid housing.
    overrides:
      bearing: ["bearing.clearance=36.0e-6"]
  housing:
    # First joint fit of issue 8 (session 1, `--model housing`): h0 + a flexible housing support, linear
    # valve law (n = 1). 4 parameters on the 11 training rows: h0 = 27.96 um [22.7, 33.2] (1 sigma); housing
    # kX = 9.11e6 N/m [7.41e6, 1.12e7], kY = 6.48e6 [5.61e6, 7.47e6], c = 1296 N s/m [829, 2026]; training
    # cost 4.96 (rms 0.74 band half-widths). It cannot fit B* and the frequencies at once: a support in
    # series divides B* and K alike (B_eq/K_eq = B_f/K_f), and the film's B*/K is set by h0 and the valve
    # law only; J3 Bxx/Byy 8.4/7.0 N/V vs 17/13 (-2.0/-1.9). Kept for comparison.
    overrides:
      bearing: ["bearing.clearance=27.96e-6"]
      rotor: ["gas_bearing.support.enabled=true", "gas_bearing.support.mass=1.5",
              "gas_bearing.support.kx=9.11e6", "gas_bearing.support.ky=6.48e6",
              "gas_bearing.support.cx=1296.0", "gas_bearing.support.cy=1296.0"]
  fitted:
    # THE RIG MODEL IN FORCE (issue 8, session 2). Nominal clearance h0 = 25 um (bearing.yaml, thesis Tab. 2.1),
    # valve law exponent n and a flexible housing support, fitted jointly on the 11 TRAINING rows (Fig. 4.2
    # f/zeta backward + forward, J2 Figs. 9-10 four injectors 0 V f/zeta, J3 Bxx/Byy, J4 criticals; 18
    # residuals, band half-width = 1 sigma); held-out rows fixed before any fit (targets.py).
    # Why these parameters (agb_tools/validation/calibrate.py docstring): the film's B*/K ~ (h0/3)|dlnCd/du|
    # (the MRE: 0.85-0.87 of it) is independent of supply pressure, Cd scale and any support in series, so J3's
    # B* together with the measured frequencies asks for a steeper valve law than the thesis' linear regression
    # (eq. 3.8 is linear in u BY ASSUMPTION, thesis l. 1310-1311); the 0 V four-injector frequencies (J2) ask for
    # a compliance in series with the film (the housing). A feed-line pressure drop was rejected: a restrictor
    # in series with the valve LOWERS B*/K by G_l/(G_l + G_o); a Cd scale leaves B*/K within 4 %.
    # Result (1 sigma from the Jacobian, fitted coordinates n, log10 k, log10 c):
    #   n  = 2.09      [1.54, 2.65]          (1 = thesis' linear law, 3 = viscous pin-to-wall slot)
    #   kX = 8.64e6 N/m [7.46e6, 1.00e7]     kY = 6.24e6 N/m [5.61e6, 6.95e6]
    #   c  = 1160 N s/m [787, 1712] (both directions); housing mass 1.5 kg estimated (rotor.yaml), not fitted.
    #   correlations |r| <= 0.22 (n-kX 0.02, n-kY 0.06, n-c -0.07, kX-kY -0.01, kX-c 0.13, kY-c 0.22).
    #   Training cost 1.488 (rms 0.41 band half-widths, reduced chi2 0.21): all 11 training rows inside.
    # With h0 free as well (`--model valve_housing`): h0 = 21.7 um [18.0, 25.4], n = 2.49, cost 1.046: the
    # improvement (delta chi2 = 0.88 for one parameter) does not ask for a clearance other than the nominal,
    # so h0 stays at the thesis' 25 um. Rigid housing (`--model valve_rigid`): cost 19.97 (h0 44 um, n 1.0):
    # the 0 V frequencies need the support.
    overrides:
      bearing: ["discharge.voltage_exponent=2.09"]
      rotor: ["gas_bearing.support.enabled=true", "gas_bearing.support.mass=1.5",
              "gas_bearing.support.kx=8.64e6", "gas_bearing.support.ky=6.24e6",
              "gas_bearing.support.cx=1160.0", "gas_bearing.support.cy=1160.0"]

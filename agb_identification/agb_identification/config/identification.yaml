# Grey-box identification (agb_identification/identifier_node.py, `agb identify`).
# Pierart 2016, J2 (IMechE J Eng Tribology) and J3: equivalent 2-DOF model,
# prediction error method, vertical and horizontal hammer impacts.

hammer:
  # [N] {(0, inf): a force peak} peak of the half-sine. J2/J3 keep the rotor amplitude "lower than 30 % of the
  # bearing gap" and give no force. With the fe_linear plant on the calibrated rig
  # (config/calibration.yaml `fitted`) 20 N gives 7.1-7.3 um at the disc and 4.0 um at the
  # journal, i.e. 29 % and 16 % of the 25 um gap (`agb identify` checks the 30 %): linear,
  # and well above any probe noise (assumed)
  peak: 20.0
  # [s] {(0, inf): a duration} pulse length. A half-sine of length T is down 3 dB at f = 0.6/T and has its
  # first zero at 1.5/T: T = 1 ms excites flat to ~350 Hz and -3 dB at 600 Hz, the
  # plastic tip's range of J2 Fig. 12(b) ("up to approximately 600 Hz"), covering the
  # first four modes (120-290 Hz). 5 samples at Ts = 0.2 ms, so the pulse is resolved
  duration: 1.0e-3

record:
  # [s] {(0, inf): a duration} fitted length after each impact: >= 5 decay times 1/(zeta wn) of the first modes
  # (zeta ~ 0.05 at 123 Hz: 26 ms; zeta 0.02: 65 ms, 3 decay times); beyond it the
  # response is below the noise (assumed; J2 Figs. 7-8 show about 0.1-0.2 s)
  window: 0.2
  # [-] {[0, inf): a count} samples kept before the impact onset (the onset is where the force first
  # exceeds onset_threshold of its peak): the fit starts from rest a few samples before the hit
  pre_samples: 5
  onset_threshold: 0.05   # [-] {(0, 1): a fraction of the force's peak} onset of an impact
  # [s] {(0, inf): a duration} reference record (same speed, no impact) for the run-out / 1X subtraction
  # (thesis sec. 2.3.1); at least two revolutions at low speed (enforced)
  reference: 0.2
  # [s] {[0, inf): a duration} settling of the unbalance response before the reference (`agb identify`):
  # > 10 decay times of the least damped first mode
  settle: 0.3
  # [s] {[0, inf): a duration} quiet time after each window before the next impact (`agb identify`)
  rest: 0.05
  # [-] {[0, 1): a relative difference} relative speed difference allowed between reference and impacts
  speed_tolerance: 0.01
  # [-] {(0, 1]: a fraction of the gap} response limit as a fraction of the bearing gap (J2/J3: 30 %); a warning, not
  # an error, since the record may still be useful
  amplitude_fraction: 0.30
  # [m] bearing gap for the amplitude check; null: bearing.clearance of bearing.yaml
  gap: null
  # [s] sample time; null: step.dt of plant.yaml (the rig's 5 kHz)
  sample_time: null
  # Physical range of one sample; outside it (or non-finite) a sample is a sensor or
  # transport fault: it is rejected (counted) and treated as missing, never fitted.
  # [m] {(0, inf): a distance} disc displacement: the journal touches down at the 36 um clearance and the
  # overhung disc moves at most a few times that; 1 mm is ~28 clearances and within the
  # range of eddy-current probes (typically 1-2 mm; the thesis does not give its probes'
  # range: assumed)
  max_displacement: 1.0e-3
  # [N] {(0, inf): the bound of a force's size} hammer force: the impacts here are 20-50 N (J2/J3 give no force; 30 % of the gap
  # is reached at about 30 N); 2.2 kN is the range of a typical modal hammer (e.g. PCB
  # 086C03, assumed) and would move the disc about 10 gaps
  max_force: 2.2e3
  # [rad/s] {(0, inf): a speed limit above standstill} encoder speed: the rig runs to 11,000 rpm (J4) and the plant's tables to
  # 12,000 rpm; 2,100 rad/s (20,000 rpm, 1.8 x the top speed) or more is a fault (assumed)
  max_speed: 2.1e3

fit:
  # [-] {(0, 1): a relative step} stop when the parameter step is below 1 % of the parameters (J2/J3: "until the
  # parameters change by less than 1 %"); also the relative cost change tol^2
  tolerance: 0.01
  # [-] {[1, inf): one iteration at least} maximum Gauss-Newton (Jacobian) iterations; the fits converge in 2-6
  max_iterations: 100
  # false: M = m0 (L L^T + s J), 4 mass coefficients as the thesis' 12 unknowns;
  # true: symmetric positive definite M (11 unknowns)
  symmetric_mass: false
  # [Hz] {(0, inf): frequencies} band for the peak picking of the initial guess: the hammer's range (J2 Fig. 12)
  band: [20.0, 600.0]

node:
  # [s] {(0, inf): a duration} how much of the stream the identifier node keeps (reference + two impacts)
  buffer: 2.0

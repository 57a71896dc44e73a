# Piezo-actuated injector valves (agb_plant_sim/piezo_valve.py, valve_node.py).
#
# Four PI P-841.3B stacks push plastic pins toward the injector orifices
# (thesis sec. 2.1.2, Fig. 2.5); each has a local discrete PD position loop
# (sec. 2.2.4.2, Fig. 2.9). Order everywhere: bottom, top, left, right.
# Voltages are amplifier-input volts 0..10 V (the stack itself sees 0..100 V,
# J2 Table 2 "travel @ 0-100 V 45 um"; the thesis always quotes 0..10 V).

# [-] valve model: piezo = the P-841.3B stacks below (hysteresis, local PD loop);
# ideal = each injector's effective voltage equals its command (for plants modelled
# without the valve stage: plant.yaml fe_linear.valves: false, equivalent_2dof)
kind: piezo

piezo:
  travel: 45.0e-6         # [m] {(0, inf): a length} extension at u_max: Table 2.2 "open/close loop travel 45 um"
  u_max: 10.0             # [V] {(0, inf): a voltage range's top} Table 2.2 "maximum voltage applied (uT) 10 V"; also the saturation of the applied voltage
  gap0: 45.0e-6           # [m] {[0, inf): a distance (0: the pin rests on the orifice)} initial pin-to-orifice distance d, sec. 2.1.2 / 2.2.4.1: set to 45 um (= full travel) so 10 V closes the injector

hysteresis:
  model: prandtl_ishlinskii  # [-] rate-independent, exact for staircase/DAC steps, closed-form calibration (reasons in piezo_valve.py docstring)
  width_fraction: 0.15    # [-] {[0, 1): a branch separation as a fraction of the travel} major-loop branch separation / travel: sec. 2.2.4.2 "equilibrium position can change approx. 15 % due to the hysteresis"
  n_operators: 10         # [-] {[1, inf): one play operator at least} play operators: assumed; 10 make the staircase loop of Fig. 2.9 smooth at 1 V steps (calibration is exact for any number)
  max_threshold: 2.5      # [V] {(0, inf): a play threshold} largest play threshold: assumed u_max/4, the largest value for which all operators are engaged mid-branch (gives the smallest steepest slope, 1 + width_fraction)
  threshold_decay: 0.0    # [1/V] weight shape exp(-decay*r): assumed uniform (the thesis gives no loop shape beyond Fig. 2.9)

stack:
  dynamics: static        # [-] "static": thesis sec. 3.2 assumption "the dynamics of the piezoactuator are neglected"; "second_order" adds the resonance below
  resonance_hz: 10000.0   # [Hz] {(0, inf): a natural frequency} Table 2.2 "unloaded resonant frequency 10 kHz +/- 10 %" (used only with dynamics: second_order)
  damping_ratio: 0.1      # [-] {[0, inf): the damping ratio of a passive mode} assumed (not in the thesis or Table 2.2); used only with dynamics: second_order

sensor:
  full_scale: 10.0        # [V] {(0, inf): a full scale} strain-gauge position reading at full travel: 10 V <-> 45 um (DS1104 ADCH5-8, sec. 2.3); assumed same scale as the command so KP is in V/V

pd:
  enabled: true           # [-] local loops on, as in the rig (sec. 2.2.4.2); false gives the open-loop ("no control") curve of Fig. 2.9
  kp: 18.2                # [V/V] sec. 2.2.4.2 "discrete time gains KP = 18.2 V/V"
  kd: -0.187              # [V s/V] sec. 2.2.4.2 "KD = -0.187 V s/V"
  derivative_filter: 97.326203  # [1/s] {(0, inf): a filter bandwidth} N of the filtered derivative (Simulink Discrete PID form, sec. 2.3): thesis silent; chosen N = kp/|kd| so the PD is the lag kp*N/(s+N), stable for stack slopes < 2.8 at 5 kHz (Simulink's default 100 is stable only below 1.157)
  reference_feedforward: true   # [-] v = r + C(z) e: thesis silent; without it the static gain is kp/(1+kp) = 0.95 and 10 V would not close the injector
  sample_time: 2.0e-4     # [s] {(0, inf): a sample time} local loop period: the dSPACE DS1104 rate Ts = 0.2 ms (J4 sec. 3.1.1); the thesis gains need Ts < 0.49 ms in this form
  settle_steps: 250       # [-] {[0, inf): a count} loop samples run at the bias on reset (50 ms, >20 closed-loop time constants of ~1 ms) so the first state is settled

pairing:
  bias: 5.0               # [V] {[0, 10]: the amplifier input range 0-10 V (thesis sec. 2.1.2; Table 2.2 uT = 10 V)} operating voltage u0 = 5 V (thesis, J3/J4 design point; agb_msgs/ValveCommand comment)
  order: [bottom, top, left, right]   # [-] fixed by agb_msgs/ValveState; bottom = bias + ux, top = bias - ux, left = bias + uy, right = bias - uy (lower voltage = less extension = more open; ux > 0 pushes the journal toward +X, the J3/J4 sign, agb_msgs/ValveCommand)

node:
  steps_per_command: 1    # [-] {[1, inf): one sample at least} local-loop samples per ValveCommand: 1 x 0.2 ms, the controller publishes at the same 5 kHz rate
  qos_depth: 100          # [-] {[1, inf): a keep-last depth holds one sample at least} keep-last depth of valve_command / valve_state: assumed, holds 20 ms of 5 kHz traffic so bursts are not dropped

staircase:                # used by `agb valve loop` and the tests (Fig. 2.9 reproduction)
  step_v: 1.0             # [V] {(0, inf): a stair height} stair height: assumed from Fig. 2.9 (0..10 V in equal stairs up and back over 25 s)
  dwell: 0.05             # [s] {(0, inf): a duration} time per stair: assumed; Fig. 2.9 holds ~1.2 s, the model is rate-independent and the loop settles in ~5 ms, so 50 ms gives the same settled points

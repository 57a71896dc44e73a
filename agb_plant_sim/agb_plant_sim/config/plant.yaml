# Plant used by plant_node (agb_plant_sim/plant_node.py).
#
# model:
#   fe_linear       - the finite-element rotor (rotor.yaml) on the MRE gas bearing
#                     (bearing.yaml) linearised about equilibrium at each speed, with
#                     the piezo valves (valve.yaml) between command and film
#                     (agb_plant_sim/fe_plant.py);
#   fe_reduced      - fe_linear reduced per speed to its modes below fe_reduced.cutoff_hz
#                     plus the static residual of the others (agb_plant_sim/fe_reduced_plant.py,
#                     modal_reduction.py): same set-up and outputs, r x r states per step;
#   fe_nonlinear    - the same FE rotor coupled to the TRANSIENT MRE film (squeeze
#                     term, orifice injection with the valves' effective voltages,
#                     the static solver's discretisation) and to the touchdown
#                     contact with rub (agb_plant_sim/fe_nonlinear_plant.py);
#   equivalent_2dof - the disc as an equivalent 2-DOF (X, Y) mass-spring-damper
#                     with a static B*: the foundation's fast plumbing stand-in.
# All report the disc about its static equilibrium and add unbalance.
model: fe_linear

fe_linear:
  max_rpm: 12000.0      # [rpm] {(0, inf): the top of a speed grid above standstill} top of the speed grid: the rig's 12,000 rpm (thesis sec. 2.1)
  speed_points: 25      # [-] {[2, inf): a grid from 0 to max_rpm has two points at least} grid of 500 rpm: gyroscopic and film coefficients vary by < 1 % between points
  valves: true          # piezo hysteresis + local PD loop in the loop (thesis sec. 2.2.4); false = ideal valves
  rotor_overrides: []   # KEY=VALUE overrides of rotor.yaml
  # J4's design point (sec. 3): injection 4 bar, u0 = 5 V on all four piezos
  bearing_overrides: ["injection.supply_pressure=4.0e5"]
  valve_overrides: []   # KEY=VALUE overrides of valve.yaml

fe_reduced:
  # Uses the fe_linear section above (rotor, film, speed grid) and reduces its
  # 144-state model at each grid speed to the modes with |lambda| <= 2 pi cutoff_hz, plus the
  # static residual of the truncated ones. [chosen] 5 kHz = the loop's sample rate: the modes
  # between Nyquist (2.5 kHz) and 5 kHz (2.4-3.0 and 4.4 kHz pairs) alias into the band of
  # the sampled model, so keeping them keeps the stepped model close to fe_linear's; the cut-off
  # lies in the spectrum's gap 4.4-6.4 kHz at every speed. 28 of 144 states. Error vs the full
  # model over 0-1 kHz (max over the grid speeds, relative to each FRF's peak; reduction_error()
  # in fe_reduced_plant.py): continuous disc 1.3e-7, journal 9.9e-7, journal velocity 8.6e-4;
  # as stepped at 5 kHz disc 1.6e-5, journal 1.8e-4, journal velocity 3.0e-2 (the aliases of
  # the truncated modes > 5 kHz); 1X unbalance response 1.4e-8. At 2 kHz (16 states): disc
  # 4.7e-4, journal 3.6e-3, velocity 0.14 as stepped.
  cutoff_hz: 5000.0     # [Hz] {(0, inf): a frequency} the cut-off explained above
  valves: true          # piezo hysteresis + local PD loop between command and film (as fe_linear)
  valve_overrides: []   # KEY=VALUE overrides of valve.yaml

fe_nonlinear:
  max_rpm: 12000.0      # [rpm] {(0, inf): the top of a speed grid above standstill} top of the speed grid of the rotor propagator and static references (as fe_linear)
  speed_points: 25      # [-] {[2, inf): a grid from 0 to max_rpm has two points at least} 500 rpm grid: the rotor matrices (gyroscopics) are blended between points, as in fe_linear
  valves: true          # piezo hysteresis + local PD loop between command and film (as fe_linear)
  rotor_overrides: []   # KEY=VALUE overrides of rotor.yaml (as fe_linear). With the calibration in force (calibration.yaml
                        #   `fitted`: gas_bearing.support, 1.5 kg housing on 8.64/6.24 MN/m, 1160 N s/m) the transient film
                        #   and the contact act in the gap journal - housing, their reaction on the housing's two DOFs
                        #   (rotor/propagator.py), as fe_linear's film; "gas_bearing.support.enabled=false" gives a rigid housing
  bearing_overrides: ["injection.supply_pressure=4.0e5"]   # J4's design point (4 bar, u0 = 5 V), as fe_linear
  valve_overrides: []
  film_grid: production # production (bearing.yaml grid, 96 x 24) | coarse (coarse_grid below)
  # coarse_grid: 4x fewer cells, same clustering. Error against the production grid (bench/bench_fe_nonlinear.py,
  #   4 bar, 5 V, weight share, calibrated rig): equilibrium 30-36 nm of 5.8-6.1 um (0.6 %), synchronous
  #   K 0.6-1.1 %, D 1.8-2.1 % (of the largest term) at 0/6,000/12,000 rpm; unbalance response at 7,500 rpm
  #   1.7 %; self-acting whirl threshold 11,236 vs 11,277 rpm (0.4 %). Cost per sample (CPU, 1 thread, load
  #   ~10): production 1.45 ms at 3,000 rpm / 4.7 ms at 7,500 rpm with the unbalance, coarse 1.2 / 2.5 ms
  coarse_grid:
    n_theta: 48         # [-] {[4, inf): a cell at least per injector (four, 90 deg apart)} circumferential cells
    n_z: 12             # [-] {[2, inf): cells on both sides of the injector plane} axial cells
  film:
    time_scheme: bdf3   # bdf3 | bdf2 | euler: backward difference of the film mass. BDF2 (L-stable) overstates the squeeze term by
                        #   (w h)^2/3 = 0.9 % at 133 Hz and Ts, which near a critical speed moves the unbalance response by 1.3 %;
                        #   BDF3 0.02 % (+0.1 % phase); stable here (film eigenvalues within 22 deg of the negative real axis)
    tolerance: 1.0e-9   # [-] {(0, 1): a relative residual} Newton stop on max |residual| / flux scale per step (static solver: 1e-10); film force error < 1e-4 N
    max_iterations: 12  # [-] {[1, inf): one iteration at least} chord-Newton iterations per step before the step is redone in film sub-steps
    refresh_ratio: 0.3  # [-] {(0, 1): a reduction factor per iteration} refactorise the film Jacobian when an iteration reduces the residual by less than this factor
    relax_factor: 100.0 # [-] {[1, inf): it relaxes the tolerance, never tightens it} a sample whose coupled and staggered film iterations both fail (a violent transient: the journal
                        #   near the sleeve in a large-unbalance run-up) is redone with the film in 4, 16, then 64 sub-steps
                        #   along the journal's path; the 64 with the tolerance x this factor (that sample's mass balance then
                        #   closes to 1e-4 instead of 1e-6). Counted in statistics() (film_substeps_m). [chosen]
    # Mixed lubrication near touchdown (the smooth-film MRE needs h > ~3 sigma, Patir & Cheng 1978, ASME J. Lubr.
    # Technol. 100:12): the film sees the journal softly saturated so that its gap never falls below min_gap.
    # sigma = composite roughness, ASSUMED ~0.7 um (ground steel journal Ra ~0.3 um, bored/honed bronze Ra ~0.5 um,
    # sigma ~ 1.25 Ra each, rms sum); the thesis gives no surface finish.
    soft_gap: 2.0e-6    # [m] {(0, inf): a gap} ~3 sigma: below this gap the film position starts to saturate (exact MRE above)
    min_gap: 0.7e-6     # [m] {(0, inf): a gap} ~sigma: smallest film gap the MRE is solved with; the contact carries the load at |e| = h0
  contact:
    # Journal (nitrided 34CrNiMo6 sleeve, rotor.yaml) on the bronze bearing sleeve (thesis sec. 2.1.2.2: "designed to be
    # easily deformable and absorb most of the damage produced by a touch-down").
    radius_fraction: 1.0   # [-] {(0, 1]: the bore is at the clearance: contact at it or inside} contact at |e| = radius_fraction x bearing.clearance (the film's h0; same as limits.journal_fraction)
    stiffness: line_contact  # [N/m] or line_contact: secant of Hertz line contact (contact.line_contact_stiffness) of the
                           #   journal (bearing.yaml radius, length, clearance; rotor.yaml journal_material) in the bronze bore
                           #   at reference_load: 1.2e9 N/m at 100 N (0.93e9 at 10 N, 1.6e9 at 1000 N); the sleeve's own
                           #   bending compliance (not modelled, wall thickness not given) would only soften it
    journal_material: sleeve_steel   # [-] a material of rotor.yaml (the journal's sleeve)
    sleeve_modulus: 110.0e9  # [Pa] {(0, inf): an elastic modulus} tin bronze (CuSn), handbook range 96-120 GPa (ASSUMED: the thesis names "bronze alloy" only)
    sleeve_poisson: 0.34     # [-] {(-1, 0.5): the Poisson ratio of a stable isotropic solid} bronze, handbook value
    reference_load: 100.0    # [N] {(0, inf): a load} load at which the secant stiffness is taken (a few times the 35 N weight share)
    restitution: 0.8       # [-] {(0, 1]: a coefficient of restitution (0, a plastic impact, has no ln e)} coefficient of restitution of a journal impact (ASSUMED: metals at impact speeds < 0.1 m/s are
                           #   typically 0.6-0.9); sets the contact damping 2 zeta sqrt(k m), zeta = -ln e / sqrt(pi^2 + ln^2 e),
                           #   m = the rigid rotor's effective mass at the journal (pivoting about the ball bearing, 4.12 kg) in
                           #   series with the housing's 1.5 kg when the housing is flexibly supported (reduced mass 1.10 kg:
                           #   the housing's support, 1/140 of the contact stiffness, does not act during an impact)
    friction: 0.3          # [-] {[0, inf): a Coulomb coefficient} Coulomb coefficient of the rub, dry steel on bronze (ASSUMED: tabulated 0.16 for bronze on steel
                           #   lubricated, 0.45-0.51 static for aluminium bronze / brass on steel clean and dry; kinetic below static;
                           #   Blau 2001, Tribol. Int. 34:585, on why such tables are only indicative)
    slip_regularisation: 0.01  # [m/s] {(0, inf): a width} tanh width of the friction sign at zero slip (journal surface speed 2 m/s at 1,000 rpm)
    substeps: 64           # [-] {[1, inf): one sub-sample at least} rotor sub-samples per sample when the journal can touch (3.1 us: the contact mode, 2.7 kHz
                           #   for the rigid rotor's 4.1 kg at the journal, lasts ~60 sub-samples per period; 16 let the FE model's
                           #   undamped modes above 40 kHz gain energy through the held contact force and chatter)
    coupling_tolerance: 1.0e-3  # [N] {(0, inf): a force tolerance} in contact the film is solved at the rotor's end position and the rotor redone with the new
                           #   film force until it changes by less than this (the contact stiffness dominates the journal)

loop:
  # [-] where the plant's effective injector voltages come from:
  #   node     - valve_node over valve_state: the rig's signal chain probe -> controller (DS1104)
  #              -> piezo valves with their local PD loop -> gas film (thesis sec. 2.3, 2.2.4.2),
  #              each a node of its own, lock-stepped per sample (plant_node.py);
  #   internal - the same valve model stepped inside the plant process (one hop less; for fast
  #              studies): the same trajectories to round-off (tests/agb_tools/test_valve_loop.py).
  valves: node

step:
  dt: 2.0e-4            # [s] {(0, inf): a sample time} 5 kHz: the dSPACE DS1104 loop rate of the rig (thesis sec. 3.3, J4: Ts = 0.2 ms)

equivalent_2dof:
  # [kg] {(0, inf): a mass} modal mass referred to the gas bearing, where the film and the valve
  # forces act: the first modes are rigid-body modes on the gas bearing
  # (J2), so m = k / w^2 with a direct film stiffness of about 4e6 N/m (the
  # 1-5e6 N/m range of the MRE model) and w = 2 pi 120 Hz gives about 7 kg.
  mass: 7.0
  frequency_x: 120.0    # [Hz] {(0, inf): a natural frequency} vertical mode: J2 reports the first system frequencies at about 120 and 140 Hz
  frequency_y: 130.0    # [Hz] {(0, inf): a natural frequency} horizontal mode: chosen inside 7,000-8,000 rpm (117-133 Hz), where J4 puts the first two critical speeds
  damping_ratio_x: 0.02 # [-] {[0, inf): the damping ratio of a passive mode} thesis Fig. 4.2: open-loop damping ratios 0.01-0.07 at 7 bar
  damping_ratio_y: 0.02 # [-] {[0, inf): the damping ratio of a passive mode} same source
  # Actuator sensitivity dF/du [N/V], J3 (7 bar, 0 rpm, u0 = 5 V): Bxx 17, Bxy 1.5,
  # Byx 0.39, Byy 13, as printed. Sign: ux > 0 closes the bottom injector (+X side)
  # and opens the top one, so the film pushes the journal toward +X (ValveCommand.msg).
  b_star: [[17.0, 1.5], [0.39, 13.0]]

unbalance:
  # [kg m] {[0, inf): the size of an unbalance (its angle is phase)} J4's "residual mass unbalance" is not quantified. Assumed: 3 g mm, a 2 um
  # mass eccentricity of the 1.5 kg disc (ISO 1940 G2.5 at 12 krpm allows ~2 um). With it
  # the uncontrolled run-up peaks at about 26 um at the disc near 8,000 rpm, past J4's
  # 20 um displacement limit as J4 Fig. 9 shows; the response is linear in me.
  me: 3.0e-6
  phase: 0.0            # [rad] angle of the unbalance at encoder angle 0

limits:
  displacement: 2.0e-5  # [m] {(0, inf): a distance} displacement limit at the disc: J4 Fig. 9 draws it at +/-20 um, "the vibration level of the rotor necessary to hit the bearings wall"
  journal_fraction: 1.0 # [-] {(0, 1]: the bore is at h0: touchdown at it or inside} journal touchdown when its distance from the bearing centre reaches this fraction of h0
  # Hammer impacts accepted by plant_node (trigger_impact, impact); larger ones are refused, counted.
  # J2/J3 keep the response under 30 % of the gap with a plastic-tip modal hammer; agb's identification
  # runs use 50 N over 1 ms. 1,000 N (20x) is an assumed bound of what a hand-held hammer gives, not a
  # thesis value: it keeps 1e308 N (issue 9) and other absurd inputs away from the physics.
  impact_force: 1000.0  # [N] {(0, inf): the bound of a force's size} largest peak |(fx, fy)|
  impact_duration: 0.1  # [s] {(0, inf): a duration} longest pulse: a plastic tip lasts ~1-2 ms (it excites up to ~600 Hz, J2); 0.1 s is a push

speed:
  max_omega: 1256.6370614359173   # [rad/s] {(0, inf): a speed limit above standstill} 12,000 rpm: turbine limit of the rig (thesis sec. 2.1)
  max_acceleration: 2000.0        # [rad/s^2] {(0, inf): a ramp limit} assumed turbine ramp limit (the thesis gives none)

noise:
  displacement_rms: 0.0  # [m] {[0, inf): an rms value} eddy-current probe noise, off by default (assumed)
  seed: 1               # [-] {[0, inf): numpy seeds are non-negative} seed of the noise generator

# Rotor finite-element model of the active-gas-bearing rig (issue 3).
# Source: Pierart, DTU 2016 thesis (§2.1.1, §3.2, Fig. 2.2c, Fig. 3.4) and its
# appendices J2 (Pierart & Santos, Proc IMechE J, 2016: Fig. 3, §"Rotor and disc")
# and J4 (Pierart & Santos, Tribology Int. 96, 2016, eqs. 16 and 19).
# SI units throughout (m, kg, Pa, N/m, N s/m).
#
# Frame: Z along the shaft axis (rotor spins about +Z), X vertical pointing DOWN
# toward the bottom injector (theta = 0 in the thesis' film thickness
# h = h0 + eX cos(theta) + eY sin(theta)), so gravity acts along +X; Y horizontal
# completing the right-handed frame.
#
# Node numbering: 0-BASED, node 0 at the free (disc) end of the shaft, node 17 at
# the coupling end; 17 elements, element e joins nodes e and e+1.
# Why: J4 eq. 16 puts the gas-bearing force rows after 24 zero rows of 72 (0-based
# DOFs 24-25 = node 6) and J4 eq. 19 C = [0_2x4 I_2 0_2x138] reads 0-based DOFs 4-5
# (node 1, the disc, "the second node" of thesis §3.2). The text's "gas bearing at
# node 6", "ball bearing at node 15" then agree with the matrices only when read
# 0-based (1-based node 6 would start at row 20). Thesis Fig. 3.4 / J2 Fig. 3 label
# the 17 ELEMENTS 1..17 from the disc end to the coupling. Per-node DOF order:
# [x, y, theta_x, theta_y] (translations first, as J4's C matrix).
#
# Every value below carries its provenance: [thesis ...] = read from the thesis,
# [calibrated ...] = reconstructed from reported results, [assumed ...] = a
# choice where the thesis is silent, with the reason.

materials:
  shaft_steel:                    # austenitic stainless steel type 314 [thesis §2.1.1; J2 "stainless steel type 314"]
    E: 200.0e9                    # [assumed] Young's modulus of AISI 314 at room temperature, datasheet value 200 GPa (29e6 psi)
    rho: 7750.0                   # [assumed] AISI 314 datasheet density 0.28 lb/in^3 = 7.75 g/cm^3 (high-Si 300 series); mass is matched by the lengths anyway
    nu: 0.29                      # [assumed] Poisson ratio of austenitic stainless (datasheets 0.27-0.30)
  sleeve_steel:                   # 34CrNiMo6, nitrided, shrink fitted at the gas bearing [thesis §2.1.1]
    E: 210.0e9                    # [assumed] EN 10083-3 quenched & tempered low-alloy steel, 210 GPa
    rho: 7850.0                   # [assumed] typical low-alloy steel density
    nu: 0.29                      # [assumed] typical low-alloy steel
  disc_steel:                     # carbon steel [thesis §2.1.1]
    E: 210.0e9                    # [assumed] carbon steel (disc is rigid in the model; E unused)
    rho: 7850.0                   # [assumed] carbon steel density; sets the disc thickness from its 1.5 kg
    nu: 0.29                      # [assumed] (unused, disc rigid)

shaft:
  # Sections from node 0 (disc end) to node 17 (coupling end). Diameters are the
  # eight of the thesis figure (Fig. 2.2c / J2 Fig. 3: 8, 16, 19, 10, 30, 30, 40, 22 mm),
  # each used once; their ORDER along the shaft and ALL lengths are reconstructed
  # (the figure's dimensions are not in the text):
  #  - the 40 mm section is the journal of the gas bearing (D = 40 mm [thesis Tab. 2.1]),
  #    i.e. the shrink-fitted sleeve over a 30 mm core;
  #  - the 10 mm section is the seat of the SKF 1200 ETN9 ball bearing (bore 10 mm,
  #    width 9 mm, SKF catalogue), with the 16 and 19 mm steps as its shoulder;
  #  - the 8 mm stub goes to the flexible coupling / encoder;
  #  - one 30 mm section carries the overhung disc up to the sleeve, the other 30 mm
  #    is the sleeve's other shoulder; the 22 mm section is the long flexible span
  #    between the bearings ("main diameters 40, 30 and 22 mm" [J2]).
  # Lengths (how they were found, see also rig.py): total 500 mm [thesis];
  # shaft mass 2.04 kg [thesis/J2] fixes the split between the 30 mm overhang
  # elements and the 22 mm span; the remaining two free lengths (30 mm shoulder
  # after the sleeve, 8 mm stub) were fitted so that the plane whose gas-bearing
  # stiffness gives a first (rigid-body) frequency of 120 Hz has its second
  # frequency at 269 Hz and the plane giving 140 Hz has 290 Hz, the four
  # frequencies of J2 ("w1..w4 = 120, 140, 269, 290 Hz"). Exact least-squares fit
  # gave 70.3 mm and 37.0 mm, rounded to 70 and 37 mm (kxx, kyy = 3.0 / 4.8e6 N/m
  # give all four at 3 krpm). Consistency with the MRE bearing (bench/
  # calib_rotor_bearing.py, tests/agb_plant_sim/test_rotor_bearing_calibration.py): at the nominal
  # 25 um clearance its film is 15.7 / 16.1e6 N/m at 7 bar (pair 169/176 Hz, 1X
  # criticals 9,020/9,730 rpm at 4 bar); the calibration in force (config/
  # calibration.yaml `fitted`: 25 um, valve law n = 2.09, the housing support below at
  # 8.64 / 6.24 MN/m) gives 127.5-127.9 / 138.2-138.5 Hz at 7 bar / 5 V (inside thesis
  # Fig. 4.2's 120-155 Hz) and criticals 7,085 / 7,577 rpm at 4 bar; the first
  # calibration's 36 um effective clearance (set `previous`) 147/154 Hz, 7,440/7,860 rpm.
  # A different admissible geometry instead (same diameters and nodes, 500 mm,
  # 2.04 kg) does NOT reproduce J2 with the stiff nominal-clearance film: best
  # 127/130/279/279 Hz for a contorted layout (bench/calib_rotor_geometry.py) --
  # an isotropic stiff film cannot split backward/forward by 20 Hz. Geometry kept.
  # The 759 Hz "first bending
  # frequency of shaft-disc" [J2, citing Morosi & Santos] was NOT used: see the
  # report of issue 3 (free-free gives it only for a stiffer shaft).
  sections:
    - name: disc_end              # shaft tip beyond the disc centre + disc seat + overhang to the sleeve
      od: 0.030                   # [thesis figure] 30 mm
      lengths: [0.010, 0.01925, 0.01925, 0.01925, 0.01925]  # [assumed] tip = 6.5 mm half disc thickness + 3.5 mm nut; [calibrated] 4 x 19.25 mm disc->sleeve (mass 2.04 kg)
      material: shaft_steel       # [thesis]
    - name: sleeve                # gas-bearing journal, node 6 at its centre
      od: 0.040                   # [thesis Tab. 2.1] journal D = 40 mm
      core_od: 0.030              # [assumed] sleeve shrink-fitted on the 30 mm shaft (the neighbouring diameter)
      lengths: [0.025, 0.025]     # [assumed] 50 mm sleeve, a little longer than the 40 mm bearing [thesis Tab. 2.1]
      material: shaft_steel       # core material [thesis]
      sleeve_material: sleeve_steel  # [thesis §2.1.1] 34CrNiMo6
      stiffness_fraction: 1.0     # [assumed] share of the sleeve's EI/GA that acts (1 = shrink fit bonds it fully; 0 = mass only). 0 lowers the 1st pair 2-2.6 %, the 2nd < 0.6 %
    - name: shoulder
      od: 0.030                   # [thesis figure] 30 mm
      lengths: [0.070]            # [calibrated] 70 mm: fit of the 120/269 and 140/290 Hz pairing (see above)
      material: shaft_steel
    - name: span                  # flexible span between the bearings
      od: 0.022                   # [thesis figure; J2 "main diameters 40, 30, 22"] 22 mm
      lengths: [0.0515, 0.0515, 0.0515, 0.0515]  # [calibrated] 4 x 51.5 mm from length 500 mm and mass 2.04 kg
      material: shaft_steel
    - name: step19
      od: 0.019                   # [thesis figure] 19 mm
      lengths: [0.015]            # [assumed] 15 mm step
      material: shaft_steel
    - name: step16
      od: 0.016                   # [thesis figure] 16 mm, ball-bearing shoulder (SKF abutment d_a >= 14 mm)
      lengths: [0.015]            # [assumed] 15 mm step
      material: shaft_steel
    - name: ball_bearing_seat     # node 15 at its centre
      od: 0.010                   # [thesis figure; SKF 1200 ETN9 bore d = 10 mm]
      lengths: [0.010, 0.010]     # [assumed] 20 mm seat for the 9 mm wide bearing, bearing centred
      material: shaft_steel
    - name: coupling_stub
      od: 0.008                   # [thesis figure] 8 mm
      lengths: [0.037]            # [calibrated] 37 mm: fit of the 120/269, 140/290 Hz pairing; closes the 500 mm
      material: shaft_steel
  expected_length: 0.500          # [thesis §2.1.1 Fig. 2.2c; J2] checked by the loader (1e-6 m)
  expected_mass: 2.04             # [thesis; J2 "total weight of 2.04 kg"] checked in tests (0.5 %)
  shear_deformation: true         # [thesis §3.2 / Morosi & Santos FE] Timoshenko element
  rotary_inertia: true            # [Timoshenko] consistent rotary inertia
  shaft_gyroscopics: true         # [assumed] thesis §3.2.2 keeps only the disc's; the shaft's adds < 0.3 % at 12 krpm; set false to follow the thesis

disc:
  node: 1                         # [thesis §3.2 "the second node"; J4 eq. 19 DOFs 4-5] 0-based
  mass: 1.5                       # [thesis §2.1.1] kg, carbon steel
  od: 0.140                       # [thesis §2.1.1] outer diameter 140 mm
  bore: 0.030                     # [assumed] mounted on the 30 mm disc-end section; thickness follows from mass and rho (13.0 mm)
  material: disc_steel            # [thesis]

ball_bearing:                     # SKF 1200 ETN9 self-aligning: translations only, no moment stiffness
  node: 15                        # [thesis §3.2; J2] 0-based
  k: 1.0e9                        # [thesis J4 §3 "k = 10^9 N/m ... large compared to the gas bearing"] isotropic
  c: 0.0                          # [thesis §3.2.2 "perfectly rigid ball bearing"] no damping

gas_bearing:
  node: 6                         # [thesis §3.2; J4 eq. 16 rows 24-25] 0-based
  # Nominal LINEAR gas bearing for the CLI and the FE-only tests (the plant uses the
  # MRE bearing's K, D table over speed). For comparison, the calibrated rig (config/
  # calibration.yaml `fitted`) at 4 bar / 5 V / 8 krpm (J4 design point): film K =
  # 6.3 / 6.2e6 N/m, D = 1810 / 1580 N s/m, in series with the housing support ~3.5 /
  # 2.9e6 N/m at 125 Hz; modes 118.2 / 126.4 / 249.4 / 270.2 Hz, zeta 0.062 / 0.052,
  # 1X criticals 7,085 / 7,577 rpm (set `previous`, 36 um rigid: 124 / 131 Hz, 7,440 / 7,860).
  # Direct stiffness in the 1-5e6 N/m range the bearing model gives; these values put
  # the two rigid-body critical speeds at about 7,300 and 7,900 rpm, inside the
  # thesis' 7,000-8,000 rpm (J4, 4 bar), with J4's design speed 8,000 rpm just above.
  nominal:
    kxx: 3.8e6                    # [assumed] N/m vertical direct stiffness (stiffer in the loaded direction)
    kxy: 0.0                      # [assumed] N/m, cross-coupling left to the bearing model
    kyx: 0.0                      # [assumed] N/m
    kyy: 3.2e6                    # [assumed] N/m horizontal direct stiffness
    dxx: 250.0                    # [assumed] N s/m: gives zeta ~ 0.02-0.03 on the first pair, inside the measured 0.01-0.07 [thesis Fig. 4.2]
    dxy: 0.0                      # [assumed] N s/m
    dyx: 0.0                      # [assumed] N s/m
    dyy: 250.0                    # [assumed] N s/m

  # Flexible support of the gas bearing's housing (rotor/bearing_support.py): the film acts
  # between the journal and a rigid housing of mass `mass` standing on springs/dampers to
  # ground (thesis §2.1.2.2, Fig. 2.4: aluminium housing + bronze sleeve + four injector
  # systems on two adjustable aluminium mounts and a sub-plate). The thesis models the bearing
  # as rigidly mounted and gives no support data. enabled: false = rigid (the thesis' model,
  # the nominal calibration); the calibration in force (config/calibration.yaml `fitted`)
  # enables it with kx 8.64e6, ky 6.24e6 N/m, c 1160 N s/m (fitted) and this mass (74 DOFs:
  # the housing's X, Y after the 72 nodal ones; use model.meta / bearing_input / housing_dofs).
  support:
    enabled: false
    mass: 1.5                     # [estimated] kg: aluminium housing (~100 x 50 mm, bore 40 mm: ~0.9 kg) +
                                  #   bronze sleeve (~0.2 kg) + four injector systems with P-841.3B stacks (~0.4 kg)
    kx: 1.0e8                     # [N/m] vertical support stiffness (default: stiff; the calibrated value is in calibration.yaml)
    ky: 1.0e8                     # [N/m] horizontal support stiffness
    cx: 0.0                       # [N s/m] vertical support damping
    cy: 0.0                       # [N s/m] horizontal support damping

sensor:
  node: 1                         # [thesis §2.1.3; J4 eq. 19] eddy-current probes at the disc, X (vertical) and Y (horizontal)

gravity: 9.81                     # [assumed] m/s^2, along +X (X points down)

analysis:
  speed_max_rpm: 12000.0          # [thesis §2.1; J4] turbine drive limit
  n_modes: 8                      # [J4 §3.1 keeps the first 8 eigenvalues]
  unbalance_kgm: 1.0e-5           # [assumed] 10 g mm residual unbalance at the disc for `agb rotor unbalance` (ISO 1940 G2.5 at 12 krpm for 3.5 kg allows ~7 g mm)

# agb sweep: how the critical speeds and the PID loop's damping and gain margins move over
# clearance x supply pressure x bias voltage x gains (1,000 points, 100 bearing solutions).
# Run: agb sweep sweep_bearing_gains   (a LocalCluster of 2 workers; --serial, --scheduler ADDR)
# Ranges: around J4's design point (25 um nominal clearance, thesis Tab. 2.1; 4 bar, J4;
# 5 V bias, J3/J4) and pid_retuned's gains (controller.yaml); chosen here, not from the thesis.
name: bearing_gains
settings:
  design_speed_rpm: 8000.0      # J4 sec. 3.1: between the two critical speeds
  controller: pid_retuned       # base gains; kp, kd below replace both channels' values
  speeds_rpm: [0.0, 4000.0, 8000.0, 12000.0]
grid:
  clearance: [2.0e-5, 2.25e-5, 2.5e-5, 2.75e-5, 3.0e-5]        # [m]
  supply_pressure: [3.0e5, 3.5e5, 4.0e5, 4.5e5, 5.0e5]         # [Pa] absolute
  bias_voltage: [3.5, 4.5, 5.5, 6.5]                           # [V]
  kp: [-5.0e4, -7.5e4, -1.0e5, -1.25e5, -1.5e5]                # [V/m] both channels
  kd: [100.0, 150.0]                                           # [V s/m] both channels

# Health and mode of the active bearing controller.

# Values of `mode` (agb_controller/pid.py MODES; SetControllerMode.srv has the same)
string MODE_OFF="off"                      # no control: output 0 (valves at the bias)
string MODE_P="p"                          # proportional (J3)
string MODE_PID="pid"                      # J4's PID, gains as printed
string MODE_LQR="lqr"                      # LQR with observer and integral action (J4)
string MODE_PID_RETUNED="pid_retuned"      # PID retuned on the calibrated model (NOT the thesis' gains)
string MODE_LQR_SCHEDULED="lqr_scheduled"  # LQR gain-scheduled over the measured speed (not in the thesis)

std_msgs/Header header
uint64 step                    # step of the last measurement answered [-]
string mode                    # one of the MODE_* constants
bool saturated_x               # ux output clamped this step
bool saturated_y               # uy output clamped this step
bool watchdog_tripped          # no valid measurement for longer than the watchdog period
bool actuator_lost             # the plant reports its valve input lost: output held at 0 (bias), state reset
float64 measurement_age        # wall time since the last valid measurement [s]
uint32 rejected_measurements   # non-finite measurements rejected so far [-]
uint32 duplicate_measurements  # measurements of an already answered step (answered again, no update) [-]
uint32 stale_measurements      # measurements older than the last answered step, dropped [-]
uint32 foreign_messages        # messages from outside the run (session, signature or unpaired sender), dropped [-]
uint32 refused_calls           # set_mode calls refused (not from an allowed caller, or unknown mode) [-]
LoopTag tag

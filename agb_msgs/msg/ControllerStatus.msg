# Health and mode of the active bearing controller.
std_msgs/Header header
uint64 step
string mode                    # "off" | "p" | "pid" | "lqr"
bool saturated_x               # ux output clamped this step
bool saturated_y               # uy output clamped this step
bool watchdog_tripped          # no measurement for longer than the watchdog period
float64 measurement_age        # time since the last valid measurement [s]
uint32 rejected_measurements   # non-finite measurements rejected so far

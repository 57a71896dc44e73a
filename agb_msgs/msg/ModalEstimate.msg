# Natural frequencies and damping ratios identified (or computed) at one speed.
# The arrays have one entry per mode, ordered by frequency.
std_msgs/Header header
float64 omega                  # spin speed at which the estimate holds [rad/s]
float64[] natural_frequency    # omega_n [Hz]
float64[] damping_ratio        # zeta [-]
string[] whirl                 # "forward" | "backward" | "" per mode
float64 fit_quality            # normalised fit of the model to the data [%], 100 = perfect
uint32 iterations              # iterations of the estimator
bool converged

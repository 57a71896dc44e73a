# Natural frequencies and damping ratios identified (or computed) at one speed.
# The arrays have one entry per mode, ordered by frequency.

# Values of `whirl`
string WHIRL_FORWARD="forward"     # the orbit turns with the rotor
string WHIRL_BACKWARD="backward"   # against it
string WHIRL_NONE=""               # not told apart (at standstill)

std_msgs/Header header
float64 omega                  # spin speed at which the estimate holds [rad/s]
float64[] natural_frequency    # omega_n [Hz]
float64[] damping_ratio        # zeta [-]
string[] whirl                 # one of the WHIRL_* constants per mode
float64 fit_quality            # normalised fit of the model to the data [%], 100 = perfect
uint32 iterations              # iterations of the estimator
bool converged

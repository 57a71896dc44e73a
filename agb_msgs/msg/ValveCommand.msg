# Differential valve command about the bias voltage (thesis: u0 = 5 V).
# ux drives the vertical pair (bottom opens while top closes for ux > 0),
# uy the horizontal pair (left opens while right closes for uy > 0).
# Each piezo receives bias +/- u and is clamped to [0, 10] V.
std_msgs/Header header
uint64 step        # step of the measurement this command answers
float64 ux         # vertical pair differential voltage [V]
float64 uy         # horizontal pair differential voltage [V]

"""agb_controller: P, PID and LQR (observer + integral action) controllers of the active gas bearing, and their node."""

# State of the four piezo-actuated injectors, order: bottom, top, left, right
# (theta = 0, 180, 90, 270 deg measured from X).
std_msgs/Header header
uint64 step
float64[4] position          # piezo stack extension [m], 0 .. 45e-6
float64[4] gap               # pin-to-orifice gap [m] (45e-6 open .. 0 closed)
float64[4] voltage           # voltage applied to each stack after the local loop [V]
float64[4] command           # voltage command per stack, bias +/- u, clamped [V]
bool[4] saturated            # command was clamped to [0, 10] V this step
uint32 rejected_commands     # non-finite commands rejected so far

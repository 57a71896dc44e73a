# Start-up handshake of the loop (topic loop_peers, transient-local, one sample
# per node): each node says who it is, which session it joined and whether its
# outputs reach the peers downstream of it. The plant steps only when its loop
# is complete (README "Start-up, pairing and threat model").

# Values of `role` (agb_plant_sim/loop_link.py ROLES)
string ROLE_PLANT="plant"
string ROLE_CONTROLLER="controller"
string ROLE_VALVE="valve"
string ROLE_RUNUP="runup"
string ROLE_RECORDER="recorder"
# Values of `state`
string STATE_WAITING="waiting"     # for a session or its inputs (see `waiting`)
string STATE_READY="ready"         # paired, subscribed: the plant may step
string STATE_RUNNING="running"     # the plant is stepping
string STATE_DONE="done"           # finished its part of the run

std_msgs/Header header
string role      # one of the ROLE_* constants
string node      # fully qualified node name, e.g. /agb/controller
string state     # one of the STATE_* constants
uint64 upstream  # sender id of the peer it takes its loop input from (0 = none yet) [-]
string waiting   # what the node still waits for (empty when ready)
LoopTag tag

# Health of the simulated plant and of its lock-stepped loop (plant_node).
# Published when the state changes and every status_every steps; transient-local
# (depth 1), so a node that starts late receives the latest one: it carries the
# run's session id (tag.session) for the start-up handshake.

# Values of `state`
string STATE_WAITING="waiting"     # for its loop peers (start-up handshake)
string STATE_RUNNING="running"     # lock-stepped with its loop input
string STATE_DEGRADED="degraded"   # loop input lost: stepping on the last input held
string STATE_DONE="done"           # ran its duration (or was stopped)
# Values of `valve_source`
string VALVE_SOURCE_NODE="node"          # effective voltages from valve_node
string VALVE_SOURCE_INTERNAL="internal"  # valve model stepped inside the plant

std_msgs/Header header
uint64 step                    # current step k (the measurement of step k is out) [-]
string state                   # one of the STATE_* constants
string valve_source            # one of the VALVE_SOURCE_* constants
float64[4] effective_voltage   # per-injector voltage the film sees over the last step, bottom, top, left, right [V]
bool holding                   # the last step advanced without its loop input: last input held
bool at_bias                   # loop input missing for longer than input_hold: valves at the bias voltage
uint32 missed_inputs           # steps advanced without their loop input (timeout or free-run while degraded) [-]
uint32 rejected_inputs         # loop inputs with non-finite or out-of-range values, rejected [-]
uint32 stale_inputs            # loop inputs answering another step than the current one, dropped [-]
uint32 foreign_messages        # messages from outside the run (session, signature or unpaired sender), dropped [-]
uint32 rejected_speed_commands # speed commands refused (non-finite, out of range) [-]
uint32 rejected_impacts        # impacts / trigger_impact calls refused (force or duration out of range) [-]
uint32 refused_calls           # service calls refused (not from the paired run-up node or an allowed caller) [-]
LoopTag tag

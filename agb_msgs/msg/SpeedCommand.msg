# Speed set-point for the drive turbine.
std_msgs/Header header   # stamp: the (simulated) time the command is issued at (orders a sender's commands)
float64 omega          # target spin speed [rad/s]
float64 acceleration   # ramp rate toward the target [rad/s^2]; 0 = step
builtin_interfaces/Time start_time   # simulated time from which the set-point holds; zero or not later than the plant's current time: at once
LoopTag tag        # sender, session, signature (LoopTag.msg)

# Surface-drive torque command of a controller node. SI units.
std_msgs/Header header       # stamp = stamp of the DrillState this command answers
uint64 state_sequence        # sequence number of the DrillState this command answers
float64 torque               # [N*m] commanded rotary-table torque u
string controller            # name of the controller that computed it

# Diagnostics of the control law (0 where the law has no such term)
float64 sliding_surface      # [rad/s] sliding variable s (paper Eq. (6))
float64 equivalent_torque    # [N*m] equivalent-control part u_eq (or the proportional part of a PI)
float64 switching_torque     # [N*m] switching part u_sw (or the integral part of a PI)
bool input_rejected          # true: the measurement was not finite, the last torque is held

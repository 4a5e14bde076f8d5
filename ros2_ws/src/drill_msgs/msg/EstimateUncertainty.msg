# Uncertainty and health of the observer's estimate on /drill/state_estimate (drill_controller.observer),
# published on /drill/state_estimate/uncertainty with the same sequence and stamp. SI units.
std_msgs/Header header       # stamp = stamp of the estimated state
uint64 sequence              # sequence of the estimated state

float64[] angle_std          # [rad] standard deviation of each body's angle estimate, table first, bit last
float64[] velocity_std       # [rad/s] of each body's speed estimate
float64 bit_torque_std       # [N*m] of the bit-torque estimate
float64 innovation_ratio     # mean normalised innovation squared of the table speed over the last second (about 1 when consistent)
uint32 frames_used           # telemetry frames filtered so far
uint32 frames_rejected       # malformed, non-finite or lost frames so far (not filtered)
uint32 frames_out_of_order   # frames that arrived after a later-sampled one (filtered from their sample)
uint32 faults                # DrillState.FAULT_* bits of this estimate (FAULT_ESTIMATE_*, FAULT_TELEMETRY_*)

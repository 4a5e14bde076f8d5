# State of the simulated drill-string as the rig's sensors report it.
# SI units: rad, rad/s, N*m, N. Bodies are ordered table first, bit last:
# [rotary table, pipe 1 .. pipe n, drill collar, bit] (n + 3 bodies, paper Eq. (1)).

# Friction phases of the bit-rock interface (paper Eq. (2), zeta -> 0 limit)
uint8 PHASE_STICK=0          # bit at rest, bit_torque equals the reaction torque
uint8 PHASE_STICK_TO_SLIP=1  # the bit broke loose during the last integration step
uint8 PHASE_SLIP=2           # bit rotating, velocity-weakening dry friction

# Plant faults (bit mask)
uint32 FAULT_NONE=0
uint32 FAULT_COMMAND_TIMEOUT=1   # watchdog: no valid command in time, fallback torque applied
uint32 FAULT_COMMAND_REJECTED=2  # a command of the active controller was rejected (non-finite torque)
uint32 FAULT_TORQUE_SATURATED=4  # the actuator limited the commanded torque
uint32 FAULT_WOB_REJECTED=8      # a weight-on-bit request was rejected since the last state
uint32 FAULT_COMMAND_SPOOFED=16  # a command named a controller its publisher's node is not
uint32 FAULT_COMMAND_SEQUENCE=32 # a second answer to one state, or an answer to a state not yet published
uint32 FAULT_OVERRUN=64          # realtime: the plant missed its wall-clock deadline before this state
                                 # (simulated time fell behind the wall clock; see run_status counters)
uint32 FAULT_FOREIGN_CLOCK=128   # a node other than the plant publishes /clock (sim-time nodes may follow it)
# Observer faults, on /drill/state_estimate (drill_controller.observer)
uint32 FAULT_ESTIMATE_DIVERGED=256   # the innovations say the filter no longer fits the readings: it was restarted
uint32 FAULT_TELEMETRY_REJECTED=512  # a malformed, non-finite or lost telemetry frame was not filtered
uint32 FAULT_TELEMETRY_LATE=1024     # lockstep: an expected frame had not come within telemetry_timeout

std_msgs/Header header       # stamp = simulated time of this state
uint64 sequence              # 0, 1, 2, ... one per published state

float64[] angles             # [rad] absolute angles phi of all n+3 bodies (measured)
float64[] velocities         # [rad/s] angular velocities of all n+3 bodies (measured)

float64 table_speed          # [rad/s] rotary-table speed (measured)
float64 bit_speed            # [rad/s] bit speed (measured)
float64 bit_torque           # [N*m] bit-rock friction torque T_b (true)
float64 weight_on_bit        # [N] weight on bit in force
float64 commanded_torque     # [N*m] torque of the command in force (zero-order hold)
float64 applied_torque       # [N*m] torque acting on the table after delay, rate limit and saturation
uint8 friction_phase         # one of PHASE_*
string active_controller     # name of the controller that drives the plant
uint32 faults                # bit mask of FAULT_*

# What the rig's surface sensors read of the top drive at one control instant (drill_plant.sensors).
# Published by the plant on /drill/surface beside the true /drill/state, one per state, same
# sequence and stamp. Readings carry the sensors' bias, noise and quantisation. SI units.
std_msgs/Header header       # stamp = simulated time of the reading (= the state's)
uint64 sequence              # sequence of the DrillState read

float64 table_angle          # [rad] top-drive encoder angle
float64 table_speed          # [rad/s] top-drive speed
float64 drive_torque         # [N*m] drive torque (from the motor current)

# What the surface system knows without sensing the string
float64 weight_on_bit        # [N] weight on bit set by the driller (in force)
float64 commanded_torque     # [N*m] torque of the command in force
string active_controller     # name of the controller that drives the plant
uint32 faults                # the plant's DrillState.FAULT_* bits of this state

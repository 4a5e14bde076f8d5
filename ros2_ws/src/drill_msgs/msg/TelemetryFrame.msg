# One decoded downhole telemetry frame (mud pulse or wired drill pipe; drill_plant.telemetry),
# published on /drill/telemetry when it has reached the surface and been decoded. SI units.
std_msgs/Header header               # stamp = simulated time the frame arrived at the surface
builtin_interfaces/Time sample_stamp # simulated time the downhole tool sampled the values
uint64 frame_index                   # frames sent since the start of the run: 0, 1, 2, ...
uint8 LINK_MUD_PULSE=1
uint8 LINK_WIRED_PIPE=2
uint8 link                           # one of LINK_*
string[] names                       # quantities of the frame, e.g. ["bit_speed"]
float64[] values                     # decoded values, quantised by the frame layout ([rad/s] for bit_speed); NaN when lost
bool lost                            # true: a bit error broke the frame's parity, values are NaN

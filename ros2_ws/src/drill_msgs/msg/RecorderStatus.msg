# Progress of a recorder, published on /drill/recorder_status (latched, reliable).
# A lockstep plant that expects a recorder does not run more than its window ahead of the
# last state written, so the record cannot lose a message however slow the recorder is.
std_msgs/Header header          # stamp = wall time of this report
string recorder                 # node name of the recorder
int64 last_state_sequence       # highest DrillState sequence written (-1: none yet)
int64 last_command_sequence     # highest TorqueCommand state_sequence written (-1: none yet)
int64 answered_through_sequence # every state up to this one is written with its active controller's
                                # answer or a flagged timeout (-1: none): a lockstep plant's window
uint64 states_written
uint64 commands_written
uint64 messages_lost            # publication-sequence gaps seen on any recorded topic
uint32 state_publishers         # matched /drill/state publishers
uint32 command_publishers       # matched /drill/torque_cmd publishers
bool run_finished               # a final RunStatus (completed, failed, stopped) has been written

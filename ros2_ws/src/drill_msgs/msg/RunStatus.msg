# How a plant run stands, published latched on /drill/run_status whenever it changes.
# A run that ends early, diverges or cannot deliver its record says so here and exits non-zero.
uint8 STATE_WAITING=0        # started, waiting for its controller (and recorder) to match
uint8 STATE_RUNNING=1
uint8 STATE_COMPLETED=2      # duration reached, last state answered and (if a recorder is expected) recorded
uint8 STATE_FAILED=3         # ended early: reason says why (divergence, recorder lost, ...)
uint8 STATE_STOPPED=4        # stopped by a signal before the duration was reached

std_msgs/Header header       # stamp = simulated time of the last state
uint8 state                  # one of STATE_*
string reason                # human-readable; empty while running normally
uint64 last_sequence         # sequence number of the last state published
uint64 expected_states       # states a complete run publishes (0: unbounded run)
string counters              # JSON object of the plant's counters (commands, rejections, timeouts, ...)

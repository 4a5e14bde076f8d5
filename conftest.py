"""Test-session settings: DDS stays on loopback, a ROS domain of the session's own."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if "DRILL_TEST_DOMAIN" not in os.environ:
    # distinct per test session; Fast DDS accepts 0..232 on Linux
    os.environ["DRILL_TEST_DOMAIN"] = str(100 + os.getpid() % 120)
os.environ["ROS_DOMAIN_ID"] = os.environ["DRILL_TEST_DOMAIN"]
os.environ.setdefault("MPLBACKEND", "Agg")

import signal  # noqa: E402


_SESSION_PID = os.getpid()


def _terminate(signum, frame):
    # a CI timeout sends SIGTERM: unwind like Ctrl-C so every fixture stops the processes it started
    if os.getpid() != _SESSION_PID:  # a forked worker keeps the default meaning
        os._exit(128 + signum)
    raise KeyboardInterrupt(f"signal {signum}")


signal.signal(signal.SIGTERM, _terminate)

"""Test-session settings: DDS stays on loopback, every test in a ROS domain of its own."""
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


import pytest  # noqa: E402


def pytest_sessionstart(session):
    # before any participant exists: no half-initialised port of a killed run can hang this one
    from drill_bringup.processes import remove_stale_shared_memory
    remove_stale_shared_memory()

_SHM = "/dev/shm"
_used_domains: set[int] = set()


def _domain_is_clean(domain: int) -> bool:
    """No Fast DDS shared-memory port of this domain is left in /dev/shm.

    A node killed while it sets up a shared-memory port leaves it half-initialised, and the next
    participant of that domain that opens the port spins forever inside Fast DDS (seen here;
    eProsima/Fast-DDS#1144, #2003). rmw_fastrtps always adds shared memory with the LOCALHOST
    discovery range, so the tests step around such ports instead: a fresh domain per test.
    """
    base = 7400 + 250 * domain  # the RTPS port mapping of the domain (PB + DG * domain)
    try:
        names = os.listdir(_SHM)
    except OSError:
        return True
    for name in names:
        if name.startswith("fastdds_port"):
            digits = name[len("fastdds_port"):].split("_")[0]
            if digits.isdigit() and base <= int(digits) < base + 250:
                return False
    return True


def _reserve_domain(domain: int):
    """An exclusive lock on ``domain`` for this test, or None if another test session holds it.

    A second session on this machine (a CI run beside a developer's ``make test``) sees a domain
    as clean until the test that took it has started its first participant, about a second later:
    the lock closes that window. The kernel drops it when the session exits, however it exits.
    """
    import fcntl
    import tempfile
    from pathlib import Path
    locks = Path(tempfile.gettempdir()) / "drill_ros_domains"
    locks.mkdir(exist_ok=True)
    f = open(locks / f"{domain}.lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    return f


@pytest.fixture(autouse=True)
def _own_ros_domain(request):
    """Each ROS test runs in a domain no earlier test (or killed run) of this machine left ports in,
    and that no other test session holds."""
    if request.node.get_closest_marker("ros") is None:
        yield
        return
    start = int(os.environ["DRILL_TEST_DOMAIN"])
    lock = None
    for i in range(231):
        domain = 1 + (start + i) % 231  # 1..231: every port of the domain below 65536
        if domain not in _used_domains and _domain_is_clean(domain):
            lock = _reserve_domain(domain)
            if lock is not None:
                break
    else:
        domain = start
    _used_domains.add(domain)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        yield
    finally:
        if lock is not None:
            lock.close()

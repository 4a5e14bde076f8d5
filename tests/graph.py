"""Helpers for the integration tests: real node processes, stopped by PID; an in-process
listener."""
# the listener lives in the package: the reliability study uses it too
from __future__ import annotations


from drill_bringup import processes
from drill_tools.listener import Listener, stamp  # noqa: F401

from drill_plant.qos import LATCHED_QOS as LATCHED, WATCH_QOS as QOS  # noqa: F401


class Graph(processes.Group):
    """Processes of one test; ``with Graph(tmp_path) as g: g.start(...)``; all stopped at exit."""



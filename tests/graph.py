"""Helpers for the integration tests: real node processes, stopped by PID; an in-process
listener."""
# the listener lives in the package: the reliability study uses it too
from __future__ import annotations


from drill_bringup import processes
from drill_tools.listener import Listener, stamp  # noqa: F401

from drill_plant.qos import LATCHED_QOS as LATCHED, WATCH_QOS as QOS  # noqa: F401


class Graph(processes.Group):
    """Processes of one test; ``with Graph(tmp_path) as g: g.start(...)``; all stopped at exit."""




def run_lockstep(g: Graph, lis: Listener, controller: str, duration: float = 2.0):
    """A lockstep plant of ``duration`` s with ``controller`` active, started once ``lis`` (a
    listener of the latched ``/drill/run_status``) hears it; returns once the plant exited 0 and
    the completed status arrived: that status."""
    from drill_msgs.msg import RunStatus
    plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                    "-p", f"duration:={duration}", "-p", f"initial_controller:={controller}",
                    "-p", "wait_for_start:=true")
    # the run is short: started once the listener hears the plant's latched status
    lis.wait_matched("/drill/run_status", 30)
    assert lis.start_plant(), "the plant refused /drill/start"
    assert plant.wait(120) == 0, g.log("plant")[-1500:]
    lis.wait_for(lambda: (st := lis.get("/drill/run_status"))
                 and st[-1].state == RunStatus.STATE_COMPLETED, 30, "the completed run status")
    return lis.get("/drill/run_status")[-1]

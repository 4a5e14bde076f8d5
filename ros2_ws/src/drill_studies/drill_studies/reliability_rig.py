"""The rig every attack of the reliability study shares: the short scenario, the outcome, bag
readers, tool runs."""

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from drill_bringup import processes
from drill_tools.bag import read_messages

LOCKSTEP_SHORT = {
    "name": "reliability_short", "description": "reliability study", "duration": 10.0,
    "control_period": 0.01,
    "plant": {"preset": "liu", "step": 0.01},
    "controllers": {"constant": {"law": "constant", "params": {"torque": 3300.0}},
                    "smc3": {"law": "smc3"}},
    "timeline": [{"time": 0.0, "activate": "constant"}, {"time": 4.0, "activate": "smc3"},
                 {"time": 7.0, "weight_on_bit": 40000.0}],
}


@dataclass
class Outcome:
    """What one attack did, as a user sees it."""

    item: str
    attack: str
    expected: str
    ok: bool = False
    observed: str = ""
    states_recorded: int | None = None
    states_expected: int | None = None
    fallback_steps: int | None = None
    exit_code: int | None = None
    wall_s: float = 0.0
    details: dict = field(default_factory=dict)


def short_scenario(**changes):
    """The short lockstep scenario (constant, then SMC III, a WOB step) with ``changes``."""
    from drill_bringup.scenario import scenario_from_dict
    return scenario_from_dict({**LOCKSTEP_SHORT, **changes})


def recorded_states(bag: Path) -> list:
    """Recorded states, one per sequence number (a lockstep plant may send a state twice)."""
    seen, out = set(), []
    for _t, m, _ in read_messages(bag, ["/drill/state"]):
        if m.sequence not in seen:
            seen.add(m.sequence)
            out.append(m)
    return out


def final_status(bag: Path):
    """The last RunStatus in the bag (None if it holds none)."""
    st = [m for _t, m, _ in read_messages(bag, ["/drill/run_status"])]
    return st[-1] if st else None


def final_counters(bag: Path) -> dict:
    """The plant's counters of the last RunStatus."""
    st = final_status(bag)
    return json.loads(st.counters) if st is not None and st.counters else {}


def executable(pkg: str, exe: str) -> str:
    """Path of a project executable, as ros2 run finds it."""
    return str(processes.find_executable(pkg, exe))


def run_tool(args: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run a tool with the project's environment; its output captured."""
    return subprocess.run(args, capture_output=True, text=True, env=processes.node_env(),
                          timeout=timeout)


def start_when_watched(lis) -> None:
    """Start a plant (``wait_for_start``) once the listener is matched to its state stream."""
    lis.wait_matched("/drill/state")
    if not lis.start_plant():
        raise RuntimeError("the plant refused /drill/start")


def wait_in_graph(node_name: str, timeout: float = 30.0, subscribes: str | None = None,
                  publishes: str | None = None) -> None:
    """Wait until ``node_name`` is in the graph with the given endpoints
    (:meth:`drill_tools.listener.Listener.wait_node`, from a listener of its own)."""
    from drill_tools.listener import Listener
    lis = Listener({}, name="reliability_graph_watch")
    try:
        lis.wait_node(node_name, timeout, subscribes=subscribes, publishes=publishes)
    finally:
        lis.close()

"""The shipped sensing scenarios through the ROS graph, measured against their offline runs.

Each of ``fig9_smc3_mud_pulse``, ``fig9_smc3_wired_pipe`` and ``fig11_smc3_mud_pulse`` runs in
lockstep (plant, telemetry node, observer node, controllers on ``input: estimate``, recorder)
and offline through the same chain (:meth:`drill_bringup.scenario.Scenario.sensing_chain`); the
row says how far apart they are, what the bag holds and how the frames were timed.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

GRAPH_SCENARIOS = ("fig9_smc3_mud_pulse", "fig9_smc3_wired_pipe", "fig11_smc3_mud_pulse")
STREAMS = ("/drill/state", "/drill/surface", "/drill/telemetry", "/drill/state_estimate",
           "/drill/state_estimate/uncertainty", "/drill/torque_cmd")


def first_answers(commands):
    """One answer per state: a state sent again (lockstep resend) is answered again, the bag keeps
    both."""
    first = {}
    for m in commands:
        first.setdefault(m.state_sequence, m)
    return list(first.values())


def _seconds(t) -> float:
    return t.sec + t.nanosec * 1e-9


def graph_row(name: str, folder: Path) -> dict[str, Any]:
    """One scenario through the graph and offline: differences, bag streams, frame timing,
    metrics."""
    from drill_bringup.scenario import load_scenario, loop_spec
    from drill_bringup.scenario_runner import run_scenario
    from drill_controller.metrics import run_metrics
    from drill_controller.sampled import run_sampled_spec
    from drill_tools.bag import read_messages
    sc = load_scenario(name)
    start = time.monotonic()
    bag = run_scenario(sc, "lockstep", folder / name)
    wall = time.monotonic() - start
    msgs = {topic: [m for _t, m, _ in read_messages(bag, [topic])] for topic in STREAMS}
    msgs["/drill/torque_cmd"] = first_answers(msgs["/drill/torque_cmd"])
    chain = sc.sensing_chain()
    off = run_sampled_spec(loop_spec(sc), sc.duration, sc.control_period, sc.step, sensing=chain)
    log = chain.arrays()
    frames = msgs["/drill/telemetry"]
    delays = [_seconds(f.header.stamp) - _seconds(f.sample_stamp) for f in frames]
    samples = [_seconds(f.sample_stamp) for f in frames]
    tel = sc.sensing_spec().telemetry
    return {
        "scenario": name, "wall": wall, "simulated": sc.duration,
        "counts": {t: len(v) for t, v in msgs.items()},
        "bit_speed_diff": float(
            np.max(np.abs(np.array([m.bit_speed for m in msgs["/drill/state"]]) - off.bit_speed))),
        "estimate_diff": float(np.max(np.abs(
            np.array([m.bit_speed for m in msgs["/drill/state_estimate"]])
            - log["bit_speed_estimate"]))),
        "frames": len(frames), "min_delay": min(delays, default=float("nan")),
        "transit": tel.depth / tel.signal_speed, "latency": tel.latency,
        "frame_time": tel.frame_time,
        "min_spacing": float(np.diff(samples).min()) if len(samples) > 1 else float("nan"),
        "faults": sum(1 for m in msgs["/drill/state_estimate"] if m.faults),
        "metrics": run_metrics(off, sc.target_speed(), sc.switch_on),
        "trace": {"time": [_seconds(m.header.stamp) for m in msgs["/drill/state"]],
                  "bit_speed": [m.bit_speed for m in msgs["/drill/state"]],
                  "estimate": [m.bit_speed for m in msgs["/drill/state_estimate"]],
                  "frame_time": [_seconds(f.header.stamp) for f in frames],
                  "frame_sample": samples, "frame_value": [f.values[0] for f in frames]},
    }


def graph_rows(folder: Path | None = None) -> list[dict[str, Any]]:
    """Every shipped sensing scenario (bags in ``folder``, or a temporary one)."""
    if folder is not None:
        return [graph_row(name, folder) for name in GRAPH_SCENARIOS]
    with tempfile.TemporaryDirectory(prefix="sensing_graph_") as d:
        return [graph_row(name, Path(d)) for name in GRAPH_SCENARIOS]

"""The paper's scenarios through the ROS graph (lockstep), read back from their bags."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from drill_tools.figures import RunTrace
from drill_tools.figures import trace_of
from drill_tools.report import bag_metrics, read_run
from drill_bringup.scenario import load_scenario
from drill_bringup.scenario_runner import run_scenario


def ros_runner(bags: Path) -> Callable[[str], tuple[RunTrace, np.ndarray, dict]]:
    """A runner for :func:`drill_studies.paper.run_all`: scenario name -> (trace, phase,
    metrics)."""
    def run(name: str):
        bag = bags / "paper" / name
        if bag.exists():
            import shutil
            shutil.rmtree(bag)
        run_scenario(load_scenario(name), "lockstep", bag)
        run_, meta = read_run(bag)
        return trace_of(run_, name), run_.phase, bag_metrics(run_, meta)
    return run

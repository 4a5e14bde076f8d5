"""`ros2 run` after `source scripts/env.sh`, as the README says, with the pip-installed ROS 2 (no
ros2cli)."""
import os
import re
import signal
import subprocess
from pathlib import Path

import pytest

from drill_msgs.msg import RunStatus
from drill_plant.step_timing import parse_described
from graph import LATCHED, Listener

ROOT = Path(__file__).resolve().parents[1]


def _shell(command: str, **kw) -> subprocess.Popen:
    """``command`` in a fresh bash that sources scripts/env.sh (keeping this test's
    ROS_DOMAIN_ID)."""
    return subprocess.Popen(["bash", "-c", f". scripts/env.sh && {command}"], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            **kw)


def test_ros2_run_runs_a_lockstep_plant_to_its_end():
    ctl = _shell("exec ros2 run drill_controller constant --ros-args -p torque:=3300.0")
    plant = _shell(
        "exec ros2 run drill_plant plant --ros-args -p clock_mode:=lockstep -p duration:=1.0")
    try:
        out, err = plant.communicate(timeout=120)
        assert plant.returncode == 0, err[-1500:]
        assert "run completed" in err or "completed" in err, err[-800:]
        # the plant's split of its steps by its own clock (docs/ros_graph.md): the answer time
        # and its own work add up to the wall time of a step
        steps, wall = re.search(r"reached: (\d+) steps in ([\d.]+) s wall", err).groups()
        split = parse_described(err)
        assert split, err[-800:]
        per_step_us = float(wall) / int(steps) * 1e6
        assert 0.8 < (split["answer_mean"] + split["own_mean"]) / per_step_us < 1.05, (
            split, per_step_us)
        assert 0 < split["own_p50"] <= split["own_p99"]
        assert 0 < split["answer_p50"] <= split["answer_p99"]
    finally:
        for p in (plant, ctl):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
                p.wait(20)


def test_sigterm_to_ros2_run_stops_the_node_itself():
    lis = Listener({"/drill/run_status": (RunStatus, LATCHED)}, name="ros2_run_watch")
    plant = _shell(
        "exec ros2 run drill_plant plant --ros-args -p clock_mode:=lockstep -p duration:=1.0")
    try:
        # waiting for its controller: in the graph, its run status latched
        lis.wait_for(lambda: lis.get("/drill/run_status"), 60, "the plant's run status")
        # ros2 run replaced itself with the node: the PID is the node's
        os.kill(plant.pid, signal.SIGTERM)
        plant.wait(20)
    finally:
        lis.close()
        if plant.poll() is None:
            os.killpg(plant.pid, signal.SIGKILL)
            plant.wait(5)
    err = plant.stderr.read()
    assert (plant.returncode == 0 and "Traceback" not in err
            and "Exception ignored" not in err), err[-1500:]
    leftover = subprocess.run(["pgrep", "-s", str(plant.pid)], capture_output=True, text=True)
    assert leftover.stdout.strip() == "", f"processes left in the session: {leftover.stdout}"


@pytest.mark.parametrize("args,code,message", [
    ("run nosuch plant", 1, "Package 'nosuch' not found"),
    ("run drill_plant nope", 1, "No executable found: drill_plant has no executable 'nope'"),
    ("run drill_plant", 2, "the following arguments are required"),
    ("topic echo /drill/state", 2, "ros2 topic: needs a full ROS 2 installation (ros2cli)"),
])
def test_ros2_refuses_in_one_line(args, code, message):
    p = _shell(f"ros2 {args}")
    out, err = p.communicate(timeout=60)
    assert p.returncode == code and message in err, (p.returncode, err)


def test_ros2_run_prefix_and_arguments_pass_through():
    p = _shell("ros2 run --prefix 'echo PREFIX' drill_plant plant --ros-args -p publish_rate:=100")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert out.split() == ["PREFIX",
                           str(ROOT / "ros2_ws/install/drill_plant/lib/drill_plant/plant"),
                           "--ros-args", "-p", "publish_rate:=100"]

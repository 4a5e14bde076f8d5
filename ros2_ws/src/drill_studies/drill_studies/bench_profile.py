"""Where a lockstep step's time goes: the plant and the controller of the lockstep benchmark
(:func:`drill_studies.bench_graph.bench_lockstep`) each under ``cProfile``, by category."""
from __future__ import annotations

import sys
from pathlib import Path

from drill_bringup import processes


def _is_wait(name: str) -> bool:
    """A profile entry of rcl's wait: the executor's, or a wait set's own (the hot path)."""
    return name.endswith("._rclpy_pybind11.wait>") or "'wait' of 'rclpy._rclpy_pybind11" in name


#: where a lockstep plant's time goes: (category, test on a profile entry's file and function)
PROFILE_CATEGORIES = (
    ("publishing (rmw write of the state, its record, /clock, its record, the command's record)",
     lambda f, n: "publish" in n and ("rclpy" in f or f == "~")),
    ("waiting in rcl (for the controller's answer, and the watch timer)",
     lambda f, n: f == "~" and _is_wait(n)),
    ("the node's loop in Python (rclpy's executor: its wait set rebuilt each spin, callback "
     "dispatch; the hot path's wait set)",
     lambda f, n: "rclpy" in f and ("executors.py" in f or "callback_groups.py" in f
                                    or "guard_condition.py" in f or "context.py" in f
                                    or "timer.py" in f or "task.py" in f)
     or "contextlib.py" in f or "hot_path.py" in f or "node_main.py" in f
     or (f == "~" and "WaitSet" in n)),
    ("serialization and messages (rclpy's, and drill_plant.wire's packing)",
     lambda f, n: "serialize" in n or "_msg" in f or "drill_msgs" in f
     or "builtin_interfaces" in f or "rosgraph_msgs" in f or "wire.py" in f
     or (f == "~" and "_struct" in n)),
    ("the plant's step (runtime, integrator, compiled core)",
     lambda f, n: "runtime.py" in f or "integrator.py" in f or "_hybrid_core" in n
     or "numpy" in f),
    ("the plant node's own Python (inputs, pacing, guards, status)",
     lambda f, n: "drill_plant" in f),
)


#: where the constant controller's time goes in the same loop (as PROFILE_CATEGORIES)
CONTROLLER_PROFILE_CATEGORIES = (
    ("publishing (rmw write of the command)",
     lambda f, n: "publish" in n and ("rclpy" in f or f == "~")),
    ("waiting in rcl (for the plant's state, and its idle time before the first and after the "
     "last)", lambda f, n: f == "~" and _is_wait(n)),
    PROFILE_CATEGORIES[2],
    ("serialization and messages (the state unpacked, the command packed: drill_plant.wire)",
     PROFILE_CATEGORIES[3][1]),
    ("the controller node's own Python and its law",
     lambda f, n: "drill_controller" in f or "drill_plant" in f or "numpy" in f),
)


def _per_step(prof: Path, categories, steps: int) -> tuple[float, dict[str, float]]:
    """(process time [s], time per step [us] by category) of a cProfile file."""
    import pstats
    stats = pstats.Stats(str(prof)).stats
    total = sum(v[2] for v in stats.values())  # tottime of every entry: the process's time
    spent = {name: 0.0 for name, _ in categories}
    for (f, _line, n), v in stats.items():
        for name, test in categories:
            if test(f, n):
                spent[name] += v[2]
                break
    return total, {**{k: v / steps * 1e6 for k, v in spent.items()},
                   "everything else (start-up imports, discovery, logging)":
                       (total - sum(spent.values())) / steps * 1e6}


def bench_lockstep_profile(smoke: bool, log_dir: Path) -> dict:
    """The lockstep loop of :func:`bench_lockstep` with the plant and the controller each under
    ``cProfile``: the time of each process by category, per step. cProfile adds its own cost to
    every Python call, so the Python categories read high; the shares say where the time goes."""
    steps = 300 if smoke else 3000
    prof, ctl_prof = log_dir / "lockstep_plant.prof", log_dir / "lockstep_controller.prof"
    # the controller's main() under cProfile: it returns on the SIGINT that stops it, and the
    # profile is written then
    code = ("import cProfile; from drill_controller.controller_node import main; "
            f"cProfile.run('main(\"constant\", [\"constant\"])', {str(ctl_prof)!r})")
    pr = processes.Group(log_dir)
    try:
        pr.start_command("constant_prof", [sys.executable, "-c", code])
        plant = pr.start_module("plant_prof", "cProfile", "-o", str(prof), "-m",
                                "drill_plant.plant_node", "--ros-args", "-p",
                                "clock_mode:=lockstep", "-p", f"duration:={steps * 0.01}", "-p",
                                "initial_torque:=3300.0")
        plant.wait(240)
    finally:
        pr.close()
    total, per_step = _per_step(prof, PROFILE_CATEGORIES, steps)
    out = {"steps": steps, "profiled_s": total, "per_step_us": per_step}
    if ctl_prof.exists():
        ctl_total, ctl_per_step = _per_step(ctl_prof, CONTROLLER_PROFILE_CATEGORIES, steps)
        out["controller"] = {"profiled_s": ctl_total, "per_step_us": ctl_per_step}
    return out

"""The plant node's configuration, without ROS: its parameters, their validation, its runtime.

:data:`PARAMETERS` is what ``ros2 param describe /drill_plant`` lists (description, unit,
range, read-only); :func:`validate` refuses what they cannot mean in one line naming the
parameter; :func:`build_runtime` makes the :class:`~drill_plant.runtime.PlantRuntime` they
describe. The node (:mod:`drill_plant.plant_node`) declares, calls these two and wires ROS.
"""
from __future__ import annotations

import math

from .command_guard import COMMAND_FILTER_MODES
from .node_main import ConfigurationError, Param, check_name
from .pacing import OVERRUN_POLICIES
from .parameters import load_parameters
from .qos import STREAM_DEPTH
from .realtime_options import RealtimeOptionError, check_realtime_options
from .requests import MAX_WEIGHT_ON_BIT
from .runtime import PlantRuntime, Realism, Watchdog
from .sensing_parameters import SENSOR_PARAMETERS

#: a rig's top drive: ~60 kN m is a typical continuous rating
DEFAULT_TORQUE_LIMIT = 60e3
PARAMETERS = {
    **SENSOR_PARAMETERS,
    "publish_surface": Param(False, "publish what the surface sensors read (sensors.*) on "
                                    "/drill/surface (a scenario with sensing: sets it; off by "
                                    "default: about 0.1 ms per state)"),
    "preset": Param("liu", "drill-string preset (a paper parameter set or a field string such as "
                           "vertical_3km, well_a) or a YAML file of either"),
    "n_pipes": Param(0, "number of drill pipes (0: the preset's)", minimum=0, maximum=10000),
    "pipe_values": Param("", "per_pipe or split ('' : the preset's)"),
    "initial_weight_on_bit": Param(-1.0, "weight on bit at start [N] (<0: the preset's)"),
    "max_weight_on_bit": Param(MAX_WEIGHT_ON_BIT, "largest accepted weight on bit [N]"),
    "step": Param(0.0, "largest integration step [s], at most the control period and the string's "
                       "RK4 stability limit (0: the period, at most 0.01 s and the limit)"),
    "publish_rate": Param(100.0, "control rate: states per simulated second [Hz]"),
    "clock_mode": Param("realtime",
                        "realtime (paced by the wall clock) or lockstep (waits for each command)"),
    "real_time_factor": Param(1.0, "realtime mode: simulated seconds per wall second"),
    "lockstep_timeout": Param(
        1.0, "lockstep mode: wall time to wait for a command before the fallback [s]"),
    "max_lockstep_timeouts": Param(10, "lockstep mode: consecutive unanswered states after which "
                                       "the run fails (0: never)", minimum=0),
    "overrun_policy": Param("warn", "realtime mode: a missed wall-clock deadline is counted, "
                                    "flagged (FAULT_OVERRUN) and logged (warn), or also fails the "
                                    "run once there are more than max_overruns (fail)"),
    "max_overruns": Param(0, "realtime mode, overrun_policy fail: overruns tolerated before the "
                             "run fails", minimum=0),
    "command_filter": Param("auto", "when the command subscription carries the DDS content "
                                    "filter that keeps other controllers' commands out of the "
                                    "plant's queue: always, or auto (realtime: always; lockstep: "
                                    "once a second command writer matches or another "
                                    "controller's command arrives)"),
    "lockstep_resend": Param(0.2, "lockstep mode: wall time after which an unanswered state is "
                                  "sent again, identical (a lost exchange need not become a "
                                  "timeout) [s]; 0: never"),
    "duration": Param(0.0, "stop after this simulated time [s] (0: run until stopped)"),
    "initial_controller": Param("constant", "name of the controller active at start"),
    "initial_torque": Param(0.0, "torque before the first command [N m]"),
    "start_timeout": Param(10.0, "wall time to wait for the active controller (and recorder) to "
                                 "match, and in realtime for the answer to state 0 that starts "
                                 "the clock [s]"),
    "discovery_time": Param(0.5, "wall time the plant listens to the graph before its first state "
                                 "[s] (an earlier plant in the domain makes this one exit 2)"),
    "wait_for_start": Param(False, "hold state 0 until /drill/start (std_srvs/Trigger) is called"),
    "recorder": Param("", "node name of a recorder the run must not outrun ('' : none)"),
    "wait_for_readers": Param("", "comma-separated node names (telemetry, observer) whose "
                                  "/drill/state or /drill/surface readers must be matched before "
                                  "state 0"),
    "recorder_window": Param(64, "lockstep: most states the plant runs ahead of the recorder",
                             minimum=1, maximum=STREAM_DEPTH // 2),
    "recorder_timeout": Param(10.0,
                              "wall time without recorder progress before the run fails [s]"),
    "final_timeout": Param(
        5.0, "wall time to wait, after the last state, for its answer and its record [s]"),
    "command_timeout": Param(
        0.0, "watchdog: simulated time without a valid command [s] (0: 3 periods)"),
    "fallback": Param("hold", "watchdog fallback: hold, zero or constant"),
    "fallback_torque": Param(0.0, "torque of the constant fallback [N m]"),
    "actuator_delay": Param(0.0, "drive dead time [s]"),
    "max_torque": Param(DEFAULT_TORQUE_LIMIT,
                        "drive saturation, upper [N m] (a top drive's rating)"),
    "min_torque": Param(-DEFAULT_TORQUE_LIMIT, "drive saturation, lower [N m]"),
    "torque_rate_limit": Param(math.inf, "drive rate limit [N m/s]"),
    "speed_noise": Param(0.0, "sensor noise std of the speeds [rad/s]"),
    "angle_noise": Param(0.0, "sensor noise std of the angles [rad]"),
    "noise_seed": Param(0, "seed of the sensor noise"),
    "speed_quantum": Param(0.0, "speed sensor resolution [rad/s]"),
    "angle_quantum": Param(0.0, "angle encoder resolution [rad]"),
    "cpu_affinity": Param(-1, "realtime option: the CPU the plant runs on (-1: any)", minimum=-1),
    "realtime_priority": Param(0, "realtime option: SCHED_FIFO at this priority, 1-99 (needs root "
                                  "or CAP_SYS_NICE; refused, the run goes on with a warning); 0: "
                                  "off", minimum=0, maximum=99),
    "gc": Param("default", "realtime option: the garbage collector during the run: default, "
                           "freeze (start-up objects never scanned again) or off"),
}


def cpu_affinity(p: dict) -> list[int]:
    """The CPUs of parameter ``cpu_affinity`` (empty: any), the other realtime options checked.

    Raises
    ------
    ConfigurationError
        A CPU this machine lacks, a priority or gc mode no process could take.
    """
    cpus = [int(p["cpu_affinity"])] if int(p["cpu_affinity"]) >= 0 else []
    try:
        check_realtime_options(cpus, int(p["realtime_priority"]), p["gc"])
    except RealtimeOptionError as exc:
        raise ConfigurationError(f"parameter {exc}") from None
    return cpus


def _positive(p: dict, *names: str) -> None:
    for name in names:
        if not (math.isfinite(p[name]) and p[name] > 0):
            raise ConfigurationError(
                f"parameter {name} must be a finite number > 0, got {p[name]!r}")


def validate(p: dict) -> None:
    """Check the values :func:`declare_parameters` returned for :data:`PARAMETERS`.

    Raises
    ------
    ConfigurationError
        One line naming the parameter.
    """
    if p["clock_mode"] not in ("realtime", "lockstep"):
        raise ConfigurationError(
            f"parameter clock_mode must be realtime or lockstep, got {p['clock_mode']!r}")
    if p["overrun_policy"] not in OVERRUN_POLICIES:
        raise ConfigurationError("parameter overrun_policy must be one of "
                                 f"{', '.join(OVERRUN_POLICIES)}, got {p['overrun_policy']!r}")
    if p["command_filter"] not in COMMAND_FILTER_MODES:
        raise ConfigurationError("parameter command_filter must be one of "
                                 f"{', '.join(COMMAND_FILTER_MODES)}, got {p['command_filter']!r}")
    _positive(p, "publish_rate", "real_time_factor", "lockstep_timeout", "start_timeout",
              "recorder_timeout", "final_timeout")
    if not (math.isfinite(p["step"]) and p["step"] >= 0):
        raise ConfigurationError(f"parameter step must be a finite number >= 0, got {p['step']!r}")
    if not (math.isfinite(p["duration"]) and p["duration"] >= 0):
        raise ConfigurationError(
            f"parameter duration must be a finite number >= 0, got {p['duration']!r}")
    if not (math.isfinite(p["discovery_time"]) and p["discovery_time"] >= 0):
        raise ConfigurationError(
            f"parameter discovery_time must be >= 0, got {p['discovery_time']!r}")
    if not (p["max_weight_on_bit"] > 0 and math.isfinite(p["max_weight_on_bit"])):
        raise ConfigurationError(f"parameter max_weight_on_bit must be a finite number > 0, "
                                 f"got {p['max_weight_on_bit']!r}")
    if not math.isfinite(p["initial_torque"]):
        raise ConfigurationError(
            f"parameter initial_torque must be finite, got {p['initial_torque']!r}")
    cpu_affinity(p)
    for name in ("initial_controller",) + (("recorder",) if p["recorder"] else ()):
        reason = check_name(f"parameter {name}", p[name])
        if reason:
            raise ConfigurationError(reason)


def build_runtime(p: dict) -> PlantRuntime:
    """The plant's ROS-free runtime for validated parameter values ``p`` (see :func:`validate`).

    Raises
    ------
    ConfigurationError
        A value that contradicts another (the step and the rate, the WOB and its limit).
    ParameterError
        The preset cannot be read or gives an invalid string.
    """
    period = 1.0 / p["publish_rate"]
    overrides = {}
    if p["n_pipes"]:
        overrides["n_pipes"] = p["n_pipes"]
    if p["pipe_values"]:
        overrides["pipe_values"] = p["pipe_values"]
    if p["initial_weight_on_bit"] >= 0:
        overrides["weight_on_bit"] = float(p["initial_weight_on_bit"])
    if p["step"] > period * (1 + 1e-9):
        raise ConfigurationError(f"parameter step ({p['step']:g} s) must not exceed the control "
                                 f"period 1/publish_rate ({period:g} s)")
    params = load_parameters(p["preset"], **overrides)
    if params.weight_on_bit > p["max_weight_on_bit"]:
        raise ConfigurationError(f"initial weight on bit {params.weight_on_bit:g} N is above "
                                 f"max_weight_on_bit {p['max_weight_on_bit']:g} N")
    realism = Realism(**{k: (float(p[k]) if k != "noise_seed" else int(p[k]))
                         for k in ("actuator_delay", "max_torque", "min_torque",
                                   "torque_rate_limit", "speed_noise", "angle_noise", "noise_seed",
                                   "speed_quantum", "angle_quantum")})
    watchdog = Watchdog(p["command_timeout"] or 3 * period, p["fallback"],
                        float(p["fallback_torque"]))
    try:
        PlantRuntime.check_step(params, p["step"] or None, period)
    except ValueError as exc:
        raise ConfigurationError(f"parameter step: {exc}") from None
    return PlantRuntime(params, period, p["step"] or None, realism, watchdog,
                        p["max_weight_on_bit"], p["initial_controller"],
                        float(p["initial_torque"]))


def describe(p: dict, runtime: PlantRuntime) -> str:
    """The plant's start-up log line: string, step, WOB, clock, controller, drive, integrator."""
    integrator = runtime.integrator
    return (f"plant {p['preset']} n={runtime.params.n_pipes} ({runtime.model.n_bodies} bodies, "
            f"step {integrator.step:.3g} s) WOB={runtime.weight_on_bit:g} N, {p['clock_mode']} at "
            f"{p['publish_rate']:g} Hz, active controller {runtime.active_controller!r}, drive "
            f"limits [{p['min_torque']:g}, {p['max_torque']:g}] N m, "
            + ("compiled" if integrator.compiled is not None else "numpy (no compiled extension)")
            + " integrator")

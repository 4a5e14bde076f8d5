"""Controller nodes: ``ros2 run drill_controller smc1 | smc2 | smc3 | baseline | constant | ...``.

Each node wraps one control law. It subscribes to ``/drill/state`` (``input``: or the observer's
``/drill/state_estimate``, or the top drive's ``/drill/surface``) and, while
the plant names it as the active controller, answers every state with a
``/drill/torque_cmd``. When it becomes active it resets its law from that
measurement (bumpless: its integrals start at switch-on). Gains are ROS
parameters named as in ``paper_gains.yaml`` (nested ones with a dot:
``estimates.table_inertia``); ``gains_file`` loads a YAML file of them.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from drill_msgs.msg import DrillState, RunStatus, SurfaceMeasurement, TorqueCommand
from drill_plant.hot_path import HotSubscription
from drill_plant.node_main import (EXECUTORS, ConfigurationError, LogThrottle, Param, check_name,
                                   declare_parameters, run_node)
from drill_plant.qos import CONTROL_QOS, LATCHED_QOS, STREAM_QOS
from drill_plant.uniqueness import UniqueNameGuard
from drill_plant.wire import checked_codec

from .base import Command, ConfigError, Measurement
from .registry import LAWS, law_parameters, load_gains, make_law
from .supervisor import Supervisor

#: wall time a controller listens to the graph before it answers: a second node of its name is
#: refused
DISCOVERY_TIME = 0.5
#: ``input`` -> (topic, message type): the true state, the observer's estimate, the top drive's
#: sensors
INPUTS = {"state": ("/drill/state", DrillState), "estimate": ("/drill/state_estimate", DrillState),
          "surface": ("/drill/surface", SurfaceMeasurement)}
#: what the surface sensors give (drill_controller.base.MEASURED)
SURFACE_READS = {"table_speed", "table_angle", "drive_torque"}


def input_refusal(law_name: str, reads: tuple[str, ...], source: str) -> str | None:
    """Why input ``source`` cannot feed a law that reads ``reads`` (None: it can)."""
    if source not in INPUTS:
        return f"parameter input must be one of {sorted(INPUTS)}, got {source!r}"
    missing = [r for r in reads if r not in SURFACE_READS]
    if source == "surface" and missing:
        return (f"parameter input: law {law_name} reads {', '.join(missing)}, which input surface "
                "(the top drive's sensors) cannot provide: use input estimate (ros2 run "
                "drill_controller observer) or state")
    return None


def surface_as_state(msg: SurfaceMeasurement) -> DrillState:
    """A surface reading in the state's form for a law that reads only the table and the drive
    torque: every body holds the table's values (a law reading any other is refused,
    :func:`input_refusal`)."""
    return DrillState(header=msg.header, sequence=msg.sequence, angles=[msg.table_angle] * 3,
                      velocities=[msg.table_speed] * 3, table_speed=msg.table_speed,
                      bit_speed=msg.table_speed, applied_torque=msg.drive_torque,
                      commanded_torque=msg.commanded_torque, weight_on_bit=msg.weight_on_bit,
                      active_controller=msg.active_controller, faults=msg.faults)


def _flatten(params: dict) -> dict:
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in v.items()})
        else:
            out[k] = v
    return out


def _nest(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        if "." in k:
            a, b = k.split(".", 1)
            out.setdefault(a, {})[b] = v
        else:
            out[k] = v
    return out


def _model_inputs(law: str, preset: str, estimate_error: float) -> dict:
    from drill_plant.parameters import ParameterError, load_parameters
    from .model_inputs import model_inputs
    try:
        return model_inputs(law, load_parameters(preset), estimate_error)
    except ParameterError as exc:
        raise ConfigurationError(f"parameter model_from: {exc}") from None
    except ConfigError as exc:
        raise ConfigurationError(f"parameter estimate_error: {exc}") from None


class ControllerNode(Node):
    """Thin ROS adapter around one :class:`drill_controller.base.ControlLaw`.

    The controller's name is its node name (``-r __node:=NAME``): the plant takes a command
    only from a publisher of the node the command names.
    """

    def __init__(self, law: str, node_name: str | None = None) -> None:
        super().__init__(node_name or law)
        fixed = declare_parameters(self, {
            "controller_name": Param(self.get_name(), "name the plant activates this controller "
                                                      "by (must be the node name)"),
            "control_period": Param(0.0, "compute a new torque at most this often [s] (0: at "
                                         "every state); held in between"),
            "gains_file": Param(
                "", "YAML file: law name -> parameters (overridden by individual parameters)"),
            "discovery_time": Param(DISCOVERY_TIME,
                                    "wall time to listen to the graph before answering [s]"),
            "model_from": Param("", "derive the law's model inputs (SMC estimates and bounds, "
                                    "impedance, top-drive inertia, SoftTorque frequency) from "
                                    "this plant preset or string ('' : the law's defaults; see "
                                    "drill_controller.model_inputs)"),
            "estimate_error": Param(
                0.0, "with model_from: relative error of every model input (-0.1: 10 % low)"),
            "executor": Param("single_threaded", "rclpy executor the node spins in: "
                                                 "single_threaded, or events "
                                                 "(rclpy.experimental.EventsExecutor: its wait "
                                                 "and dispatch in C++, docs/benchmarks.md; "
                                                 "experimental in rclpy)"),
            "input": Param("state", "what the law is given: state (/drill/state, the truth, as "
                                    "the paper assumes), estimate (/drill/state_estimate, the "
                                    "observer's) or surface (/drill/surface, the top drive's "
                                    "sensors; laws that read downhole values are refused)"),
        })
        if fixed["executor"] not in EXECUTORS:
            raise ConfigurationError(f"parameter executor must be one of {list(EXECUTORS)}, got "
                                     f"{fixed['executor']!r}")
        #: what run_node spins this node in (drill_plant.node_main.make_executor)
        self.executor_kind = fixed["executor"]
        self.name_ = fixed["controller_name"]
        reason = check_name("parameter controller_name", self.name_)
        if reason:
            raise ConfigurationError(reason)
        if self.name_ != self.get_name():
            raise ConfigurationError(f"parameter controller_name ({self.name_!r}) must be the "
                                     f"node name ({self.get_name()!r}): run with -r "
                                     f"__node:={self.name_}")
        defaults = _flatten(law_parameters(law))
        if fixed["model_from"]:
            defaults.update(_flatten(_model_inputs(law, fixed["model_from"],
                                                   fixed["estimate_error"])))
        if fixed["gains_file"]:
            try:
                defaults.update(_flatten(load_gains(fixed["gains_file"]).get(law, {})))
            except ConfigError as exc:
                raise ConfigurationError(f"parameter gains_file: {exc}") from None
        self.law_name = law
        self.gain_names = list(defaults)
        values = declare_parameters(self, {
            key: Param(float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v,
                       f"{law} parameter {key} (takes effect at the next state)", read_only=False)
            for key, v in defaults.items()})
        self.gains = values
        first = make_law(law, _nest(values), name=self.name_)
        self.input = fixed["input"]
        reason = input_refusal(law, first.reads(), self.input)
        if reason:
            raise ConfigurationError(reason)
        self.supervisor = Supervisor({self.name_: first})
        self.period = float(fixed["control_period"])
        if not (math.isfinite(self.period) and self.period >= 0):
            raise ConfigurationError(f"parameter control_period must be >= 0, got {self.period!r}")
        self.exit_code = 0
        self.done = False
        self._last_compute = -math.inf
        self._held: Command | None = None
        self._pending = None  # a validated law with new gains, taken at the next state
        #: the last answer (its state's sequence, its bytes), for a repeated state
        self._answer: tuple[int, bytes] | None = None
        #: the newest state of this run (sequence, stamp [ns]); a state before it starts a new run
        self._newest: tuple[int, int] | None = None
        self._input_throttle = LogThrottle(1.0)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self._created = time.monotonic()
        self._discovery_time = fixed["discovery_time"]
        self.pub = None
        self._state_sub = None
        #: the states and the commands packed and unpacked without Python messages
        #: (drill_plant.wire)
        self.state_wire = checked_codec(DrillState, surface_as_state(SurfaceMeasurement(
            sequence=3, table_angle=0.5, table_speed=1.25, active_controller=self.name_)))
        self.command_wire = checked_codec(TorqueCommand, TorqueCommand(
            state_sequence=3, torque=1.5, controller=self.name_, input_rejected=True))
        self._guard = UniqueNameGuard(self, self.name_, self.on_duplicate)
        self._startup = self.create_timer(0.05, self.on_startup)

    def on_duplicate(self, why: str) -> None:
        """This node is the later of two of one name: it steps aside (exit 2)."""
        self.get_logger().error(f"{why}: refusing to run (a second controller of one name would "
                                "answer every state twice)")
        self.exit_code, self.done = 2, True

    def on_startup(self) -> None:
        """After the discovery window (an earlier namesake is usually heard by then), join the
        loop: listen to the states, and offer commands once this node's state reader has matched a
        plant.

        The command writer is what makes a plant count this controller as running (a strict switch
        to it is accepted then). A match is two discoveries, one per side, and either can lag by a
        discovery repair (seconds): created after this side's match, the writer's presence in the
        graph means this controller hears the plant's states; the plant waits for its own side.
        """
        if time.monotonic() - self._created < self._discovery_time or self.done:
            return
        if self._state_sub is None:
            topic, msg_type = INPUTS[self.input]
            if msg_type is DrillState:  # taken as bytes, unpacked by the codec
                self._state_sub = self.create_subscription(msg_type, topic, self.on_state_data,
                                                           CONTROL_QOS, raw=True)
            else:
                self._state_sub = self.create_subscription(
                    msg_type, topic, lambda m: self.on_state(self.state_wire.Fields._make(
                        self.state_wire.values_of(surface_as_state(m)))), CONTROL_QOS)
            self.create_subscription(RunStatus, "/drill/run_status", self.on_run_status,
                                     LATCHED_QOS)
            self.get_logger().info(f"{self.law_name} controller {self.name_!r} joined: listening "
                                   f"for a plant on {topic} (input {self.input})")
        if self._state_sub.get_publisher_count() >= 1:
            self._offer_commands()
        # else: no plant heard yet, checked again at the next tick

    def _offer_commands(self) -> None:
        """Create the command writer (once): this controller hears a plant."""
        if self.pub is not None:
            return
        self._startup.cancel()
        self.pub = self.create_publisher(TorqueCommand, "/drill/torque_cmd", STREAM_QOS)
        # each state is waited for on a wait set of the state subscription alone, the executor
        # spun for everything else between (drill_plant.hot_path, node_main.spin)
        self.hot_path = HotSubscription(self._state_sub, self.context)
        self.get_logger().info(
            f"{self.law_name} controller {self.name_!r} ready (hears a plant's states)")

    def on_set_parameters(self, params) -> SetParametersResult:
        """Take new gains at run time if the law accepts them all (``ros2 param set``); else
        refuse."""
        changes = {p.name: p.value for p in params if p.name in self.gain_names}
        if not changes:
            return SetParametersResult(successful=True)
        merged = {**self.gains, **changes}
        for name, value in changes.items():
            if isinstance(self.gains[name],
                          float) and isinstance(value, int) and not isinstance(value, bool):
                merged[name] = float(value)
        try:
            new = make_law(self.law_name, _nest(merged), name=self.name_)
        except (ConfigError, TypeError, ValueError) as exc:
            self.get_logger().warning(f"gain change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        reason = input_refusal(self.law_name, new.reads(), self.input)
        if reason:
            self.get_logger().warning(f"gain change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self.gains, self._pending = merged, (new, changes)
        return SetParametersResult(successful=True)

    def new_run(self, why: str) -> None:
        """Forget everything of the last run: the next state it answers is a first one."""
        if self._newest is None and self.supervisor.active is None and self._answer is None:
            return
        self.get_logger().info(f"new run ({why}): law reset, nothing carried over")
        self.supervisor.deactivate()
        self._answer, self._held, self._newest = None, None, None
        self._last_compute = -math.inf

    def on_run_status(self, msg: RunStatus) -> None:
        """A plant waiting to start is a new run: forget everything of the last one."""
        if msg.state == RunStatus.STATE_WAITING:
            self.new_run("the plant is waiting to start")

    def on_state_data(self, data: bytes) -> None:
        """A state's bytes: unpacked and answered (an unreadable one is logged and dropped)."""
        try:
            fields = self.state_wire.decode(data)
        except ValueError as exc:
            if self._input_throttle():
                self.get_logger().warning(f"unreadable state dropped: {exc}")
            return
        self.on_state(fields)

    def on_state(self, msg) -> None:
        """Answer a state (its fields, :attr:`state_wire` ``.Fields``): one command per state, its
        sequence and stamp copied (the contract)."""
        if self.done:
            return
        self._offer_commands()  # a state heard is a match, whatever the tick has seen
        stamp_ns = msg.header_stamp_sec * 1_000_000_000 + msg.header_stamp_nanosec
        t = msg.header_stamp_sec + msg.header_stamp_nanosec * 1e-9
        if self._newest is not None and (msg.sequence, stamp_ns) < self._newest:
            self.new_run(f"state {msg.sequence} at t = {stamp_ns * 1e-9:.3f} s after state "
                         f"{self._newest[0]}")
        self._newest = max(self._newest or (msg.sequence, stamp_ns), (msg.sequence, stamp_ns))
        if self._pending is not None:
            new, changes = self._pending
            self._pending = None
            self.supervisor.retune(self.name_, new)
            self._held = None
            self.get_logger().info(f"gains {changes} in force from state {msg.sequence} "
                                   f"(t = {t:.3f} s)")
        if msg.active_controller != self.name_:
            if self.supervisor.active is not None:
                self.get_logger().info(f"deactivated at t = {t:.3f} s")
                self.supervisor.deactivate()
                self._answer = None
            return
        if self._answer is not None and self._answer[0] == msg.sequence:
            # a repeated state (lockstep resend): the same answer again
            self.pub.publish(self._answer[1])
            return
        m = Measurement(t, np.asarray(msg.angles), np.asarray(msg.velocities), msg.applied_torque)
        if (self.supervisor.active is None or self._held is None
            or t - self._last_compute >= self.period - 1e-9):
            cmd, activated = self.supervisor.step(self.name_, m)
            if activated:
                self.get_logger().info(f"activated at t = {t:.3f} s (state {msg.sequence})")
            self._held, self._last_compute = cmd, t
            if cmd.input_rejected and self._input_throttle():
                self.get_logger().warning("non-finite measurement: holding the last torque")
        cmd = self._held
        data = self.command_wire.encode(self.command_wire.Fields(
            header_stamp_sec=msg.header_stamp_sec, header_stamp_nanosec=msg.header_stamp_nanosec,
            header_frame_id=msg.header_frame_id, state_sequence=msg.sequence, torque=cmd.torque,
            controller=self.name_, sliding_surface=cmd.sliding_surface,
            equivalent_torque=cmd.equivalent, switching_torque=cmd.switching,
            input_rejected=cmd.input_rejected))
        self.pub.publish(data)
        self._answer = (msg.sequence, data)


def main(law: str | None = None, argv: list[str] | None = None) -> int:
    """``ros2 run drill_controller <law>``: the controller node of ``law`` (exit 2: unknown law).
    """
    if law not in LAWS:
        print(f"controller: unknown control law {law!r}; known: {sorted(LAWS)}", file=sys.stderr)
        return 2
    return run_node(lambda: ControllerNode(law), law, (ConfigError, ValueError),
                    done=lambda node: node.done, argv=argv)


def main_law(argv: list[str] | None = None) -> int:
    """``ros2 run drill_controller law NAME [--ros-args ...]``: any law by name, plugin laws
    included."""
    from rclpy.utilities import remove_ros_args
    args = remove_ros_args(list(sys.argv if argv is None else argv))[1:]
    if len(args) != 1:
        print(f"usage: law NAME [--ros-args ...]; NAME one of {sorted(LAWS)}", file=sys.stderr)
        return 2
    return main(args[0], argv)


def _entry(law: str):
    def run() -> int:
        return main(law)
    run.__name__ = f"main_{law}"
    return run


for _law in LAWS:
    globals()[f"main_{_law}"] = _entry(_law)

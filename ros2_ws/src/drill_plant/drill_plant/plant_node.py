"""Plant node: ``ros2 run drill_plant plant``.

Publishes ``/drill/state`` (drill_msgs/DrillState) and ``/clock`` every control
period, applies the commands of the active controller from ``/drill/torque_cmd``,
takes WOB steps on ``/drill/wob`` (std_msgs/Float64, N) and
``/drill/set_weight_on_bit``, and switches controllers on
``/drill/switch_controller``. See docs/ros_graph.md.
"""
from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from drill_msgs.msg import DrillState, TorqueCommand
from drill_msgs.srv import SetWeightOnBit, SwitchController

from .node_main import run_node
from .parameters import ParameterError, load_parameters
from .runtime import PlantRuntime, Realism, Watchdog

#: control-loop QoS: reliable (lockstep must not lose a state), shallow queue
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)
#: latched: late joiners get the active controller
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: wall time the plant waits, after the last state, for its answer [s]
FINAL_ANSWER_WAIT = 2.0

PARAMETERS = {
    # name: (default, description)
    "preset": ("liu", "drill-string preset name or YAML file"),
    "n_pipes": (0, "number of drill pipes (0: the preset's)"),
    "pipe_values": ("", "per_pipe or split ('' : the preset's)"),
    "initial_weight_on_bit": (-1.0, "weight on bit at start [N] (<0: the preset's)"),
    "max_weight_on_bit": (500e3, "largest accepted weight on bit [N]"),
    "step": (0.01, "largest integration step [s]"),
    "publish_rate": (100.0, "control rate: states per simulated second [Hz]"),
    "clock_mode": ("realtime", "realtime (paced by the wall clock) or lockstep (waits for each command)"),
    "real_time_factor": (1.0, "realtime mode: simulated seconds per wall second"),
    "lockstep_timeout": (1.0, "lockstep mode: wall time to wait for a command before the fallback [s]"),
    "duration": (0.0, "stop after this simulated time [s] (0: run until stopped)"),
    "initial_controller": ("constant", "name of the controller active at start"),
    "initial_torque": (0.0, "torque before the first command [N m]"),
    "start_timeout": (10.0, "lockstep mode: wall time to wait for the active controller to appear [s]"),
    "wait_for_start": (False, "hold state 0 until /drill/start (std_srvs/Trigger) is called"),
    "command_timeout": (0.0, "watchdog: simulated time without a valid command [s] (0: 3 periods)"),
    "fallback": ("hold", "watchdog fallback: hold, zero or constant"),
    "fallback_torque": (0.0, "torque of the constant fallback [N m]"),
    "actuator_delay": (0.0, "drive dead time [s]"),
    "max_torque": (math.inf, "drive saturation, upper [N m]"),
    "min_torque": (-math.inf, "drive saturation, lower [N m]"),
    "torque_rate_limit": (math.inf, "drive rate limit [N m/s]"),
    "speed_noise": (0.0, "sensor noise std of the speeds [rad/s]"),
    "angle_noise": (0.0, "sensor noise std of the angles [rad]"),
    "noise_seed": (0, "seed of the sensor noise"),
    "speed_quantum": (0.0, "speed sensor resolution [rad/s]"),
    "angle_quantum": (0.0, "angle encoder resolution [rad]"),
}


class PlantNode(Node):
    """Thin ROS adapter around :class:`drill_plant.runtime.PlantRuntime`."""

    def __init__(self) -> None:
        super().__init__("drill_plant")
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.cfg = p
        overrides = {}
        if p["n_pipes"]:
            overrides["n_pipes"] = p["n_pipes"]
        if p["pipe_values"]:
            overrides["pipe_values"] = p["pipe_values"]
        if p["initial_weight_on_bit"] >= 0:
            overrides["weight_on_bit"] = float(p["initial_weight_on_bit"])
        if p["clock_mode"] not in ("realtime", "lockstep"):
            raise ValueError(f"parameter clock_mode must be realtime or lockstep, got {p['clock_mode']!r}")
        for name in ("publish_rate", "real_time_factor", "lockstep_timeout", "step"):
            if not (math.isfinite(p[name]) and p[name] > 0):
                raise ValueError(f"parameter {name} must be > 0, got {p[name]!r}")
        period = 1.0 / p["publish_rate"]
        params = load_parameters(p["preset"], **overrides)
        realism = Realism(**{k: (float(p[k]) if k != "noise_seed" else int(p[k]))
                             for k in ("actuator_delay", "max_torque", "min_torque", "torque_rate_limit",
                                       "speed_noise", "angle_noise", "noise_seed", "speed_quantum",
                                       "angle_quantum")})
        watchdog = Watchdog(p["command_timeout"] or 3 * period, p["fallback"], float(p["fallback_torque"]))
        self.rt = PlantRuntime(params, period, p["step"], realism, watchdog, p["max_weight_on_bit"],
                               p["initial_controller"], float(p["initial_torque"]))
        self.lockstep = p["clock_mode"] == "lockstep"
        self.duration = float(p["duration"])
        self.done = False
        # after the last state: wall time by which its answer must have arrived (None: running)
        self._final_deadline: float | None = None

        self.state_pub = self.create_publisher(DrillState, "/drill/state", CONTROL_QOS)
        self.clock_pub = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        self.active_pub = self.create_publisher(String, "/drill/active_controller", LATCHED_QOS)
        self.create_subscription(TorqueCommand, "/drill/torque_cmd", self.on_command, CONTROL_QOS)
        self.create_subscription(Float64, "/drill/wob", self.on_wob, CONTROL_QOS)
        self.create_service(SwitchController, "/drill/switch_controller", self.on_switch)
        self.create_service(SetWeightOnBit, "/drill/set_weight_on_bit", self.on_set_wob)
        self._fallback_logged = False
        self._awaiting = False
        self._wait_start = 0.0
        self._switch_pending: tuple[str, float, int] | None = None

        self._started = False
        self._start_wall = time.monotonic()
        self._start_allowed = not p["wait_for_start"]
        self.create_service(Trigger, "/drill/start", self.on_start)
        if self.lockstep:
            self.create_timer(min(0.05, p["lockstep_timeout"] / 4), self.on_lockstep_watch)
        else:
            if self._start_allowed:
                self._started = True
                self._start_wall = time.monotonic()
                self.begin_cycle()
            self.create_timer(period / p["real_time_factor"], self.on_realtime_tick)
        self.get_logger().info(
            f"plant {p['preset']} n={params.n_pipes} WOB={self.rt.weight_on_bit:g} N, "
            f"{p['clock_mode']} at {p['publish_rate']:g} Hz, active controller {self.rt.active_controller!r}, "
            f"{'compiled' if self.rt.integrator.compiled is not None else 'numpy (no compiled extension)'} integrator")

    # -- cycle --------------------------------------------------------------
    def begin_cycle(self) -> None:
        """Apply due events and publish state k."""
        for kind, value in self.rt.apply_due_events():
            if kind == "switch":
                self._switch_pending = (value, time.monotonic(), self.rt.k)
                self.get_logger().info(f"controller {value!r} active from t = {self.rt.time:.3f} s")
                self.active_pub.publish(String(data=value))
            else:
                self.get_logger().info(f"weight on bit {value:g} N from t = {self.rt.time:.3f} s")
        if self.rt.k == 0:
            self.active_pub.publish(String(data=self.rt.active_controller))
            self._first_state_wall = time.monotonic()
        self.publish_state()
        self._awaiting, self._wait_start = True, time.monotonic()

    def end_cycle(self, timed_out: bool = False) -> None:
        """Integrate [t_k, t_k+1) and start the next cycle."""
        self._awaiting = False
        try:
            self.rt.advance(timed_out)
        except FloatingPointError as exc:
            self.get_logger().error(f"{exc}; state held, stopping")
            self.done = True
            return
        if self.rt.in_fallback and not self._fallback_logged:
            self.get_logger().warning(
                f"no valid command from {self.rt.active_controller!r}: fallback {self.rt.watchdog.fallback!r} "
                f"({self.rt.applied_torque:g} N m)")
            self._fallback_logged = True
        elif not self.rt.in_fallback and self._fallback_logged:
            self.get_logger().info(f"commands from {self.rt.active_controller!r} again: normal operation")
            self._fallback_logged = False
        if self.duration and self.rt.time >= self.duration - 1e-9:
            self.publish_state()
            wall = time.monotonic() - self._first_state_wall
            self.get_logger().info(f"duration {self.duration:g} s reached: {self.rt.k} steps in {wall:.3f} s wall "
                                   f"({self.rt.k / wall:.1f} steps/s); counters {self.rt.counters}")
            # exiting at once can drop the last state before the controller has it, and its answer
            # would be missing from the record: wait for that answer (bounded)
            self._final_deadline = time.monotonic() + FINAL_ANSWER_WAIT
            return
        self.begin_cycle()

    def publish_state(self) -> None:
        rt = self.rt
        angles, velocities = rt.measurement()
        msg = DrillState()
        sec = math.floor(rt.time)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(round((rt.time - sec) * 1e9)) % 1000000000
        msg.header.frame_id = "drill_string"
        msg.sequence = rt.k
        msg.angles, msg.velocities = angles.tolist(), velocities.tolist()
        msg.table_speed, msg.bit_speed = float(velocities[0]), float(velocities[-1])
        msg.bit_torque = rt.bit_torque()
        msg.weight_on_bit = float(rt.weight_on_bit)
        msg.commanded_torque = rt.commanded_torque
        msg.applied_torque = rt.applied_torque
        msg.friction_phase = rt.phase
        msg.active_controller = rt.active_controller
        msg.faults = rt.take_faults()
        clock = Clock()
        clock.clock = msg.header.stamp
        self.clock_pub.publish(clock)
        self.state_pub.publish(msg)

    def on_start(self, req: Trigger.Request, res: Trigger.Response):
        res.success, res.message = not self._started, "started" if not self._started else "already running"
        self._start_allowed = True
        self._start_wall = time.monotonic()
        if not self.lockstep and not self._started:
            self._started = True
            self._start_wall = time.monotonic()
            self.begin_cycle()
        return res

    def check_final_answer(self) -> None:
        if self._final_deadline is not None and time.monotonic() > self._final_deadline:
            self.get_logger().warning(f"no answer to the last state {self.rt.k} within {FINAL_ANSWER_WAIT:g} s")
            self.done = True

    def on_realtime_tick(self) -> None:
        if self._final_deadline is not None:
            self.check_final_answer()
        if not self._started or self.done or self._final_deadline is not None:
            return
        # keep simulated time on the wall clock: a late tick catches up (at most 10 steps)
        due = (time.monotonic() - self._start_wall) * self.cfg["real_time_factor"] / self.rt.control_period
        for _ in range(max(1, min(10, int(due) - self.rt.k))):
            self.end_cycle()
            if self.done:
                break

    def on_lockstep_watch(self) -> None:
        if self._final_deadline is not None:
            self.check_final_answer()
            return
        if not self._started and self._start_allowed:
            # lockstep starts once the active controller listens and answers
            ready = (self.rt.active_controller in self.get_node_names()
                     and self.count_publishers("/drill/torque_cmd") > 0
                     and self.count_subscribers("/drill/state") > 0)
            if ready or time.monotonic() - self._start_wall > self.cfg["start_timeout"]:
                self._started = True
                self.begin_cycle()
            return
        if self._started and self._awaiting and not self.done and \
                time.monotonic() - self._wait_start > self.cfg["lockstep_timeout"]:
            self.end_cycle(timed_out=True)

    # -- inputs -------------------------------------------------------------
    def on_command(self, msg: TorqueCommand) -> None:
        rt = self.rt
        if self._final_deadline is not None:
            self.done = self.done or (msg.state_sequence == rt.k and msg.controller == rt.active_controller)
            return
        if self.lockstep and msg.state_sequence != rt.k:
            return  # an answer to an old state
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        reason = rt.submit_command(msg.torque, msg.controller, stamp)
        if reason is not None and msg.controller == rt.active_controller:
            self.get_logger().warning(f"command rejected: {reason}", throttle_duration_sec=1.0)
            return
        if reason is None and self._switch_pending and self._switch_pending[0] == msg.controller:
            name, t0, k0 = self._switch_pending
            self._switch_pending = None
            self.get_logger().info(
                f"switch to {name!r} completed: first command {(time.monotonic() - t0) * 1e3:.2f} ms "
                f"after the boundary, answering state {msg.state_sequence} (switch state {k0})")
        if reason is None and self.lockstep and self._awaiting:
            self.end_cycle()

    def on_wob(self, msg: Float64) -> None:
        reason = self.rt.request_wob(msg.data)
        if reason is not None:
            self.get_logger().warning(f"/drill/wob rejected: {reason} "
                                      f"({self.rt.counters['wob_rejected']} rejected so far)")

    def on_set_wob(self, req: SetWeightOnBit.Request, res: SetWeightOnBit.Response):
        at = req.at_time if req.at_time > self.rt.time else None
        reason = self.rt.request_wob(req.weight_on_bit, at)
        res.ok, res.message = reason is None, reason or f"WOB {req.weight_on_bit:g} N at t = {at or self.rt.time:g} s"
        if reason:
            self.get_logger().warning(f"set_weight_on_bit rejected: {reason}")
        return res

    def on_switch(self, req: SwitchController.Request, res: SwitchController.Response):
        rt = self.rt
        target = req.activate_controller
        if req.deactivate_controller and req.deactivate_controller != rt.active_controller \
                and req.strictness == SwitchController.Request.STRICT:
            res.ok, res.message = False, f"{req.deactivate_controller!r} is not active ({rt.active_controller!r} is)"
        elif not target:
            res.ok, res.message = False, "nothing to activate (a plant always has one active controller: " \
                                         "activate the fallback controller instead)"
        elif req.strictness == SwitchController.Request.STRICT and target not in self.get_node_names():
            res.ok, res.message = False, f"controller {target!r} is not running (strict switch)"
        else:
            t = rt.request_switch(target, req.activate_at)
            res.ok, res.switch_time = True, t
            res.message = f"{target!r} active from t = {t:.3f} s"
        res.active_controller = rt.active_controller
        if not res.ok:
            self.get_logger().warning(f"switch refused: {res.message}")
        return res


def main(argv: list[str] | None = None) -> int:
    return run_node(PlantNode, "plant", (ParameterError, ValueError), done=lambda node: node.done, argv=argv)


if __name__ == "__main__":
    sys.exit(main())

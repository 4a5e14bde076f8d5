"""Plant node: ``ros2 run drill_plant plant``, ROS wiring over ROS-free parts.

Publishes ``/drill/state`` (drill_msgs/DrillState, the truth), ``/drill/surface`` (what the
surface sensors read, :mod:`.surface_stream`) and ``/clock`` every control period, applies the
active controller's commands from ``/drill/torque_cmd``, takes WOB steps on ``/drill/wob``
(std_msgs/Float64, N) and ``/drill/set_weight_on_bit``, switches on ``/drill/switch_controller``,
and reports how the run stands on ``/drill/run_status`` (latched); docs/ros_graph.md. The parts:
:mod:`.plant_config`, :mod:`.runtime`, :mod:`.pacing`, :mod:`.recorder_gate`,
:mod:`.command_guard` (which commands count), :mod:`.requests`; the callbacks of what it
receives: :mod:`.plant_inputs`; start-up, the watch timer and the end of a run:
:mod:`.plant_lifecycle`. A run that cannot finish as asked exits 1, saying why.
"""
from __future__ import annotations

import json
import sys
import time

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from drill_msgs.msg import DrillState, RecorderStatus, RunStatus, TorqueCommand
from drill_msgs.srv import SetWeightOnBit, SwitchController

from .command_guard import (CommandGuard, command_filter, filter_expression,
                            filtered_from_start, needs_filter)
from .hot_path import HotSubscription, PacedSteps
from .node_main import LogThrottle, declare_parameters, run_node
from .parameters import ParameterError
from .plant_config import PARAMETERS, build_runtime, cpu_affinity, describe, validate
from .recorder_gate import RecorderGate
from .qos import (CLOCK_QOS, CONTROL_QOS, LATCHED_QOS, RECORD_STREAM_QOS, RECORD_TOPICS,
                  STREAM_QOS, quiet_publisher, quiet_subscription)
from .plant_inputs import PlantInputs
from .plant_lifecycle import PlantLifecycle
from .pacing import AnswerDeadline, AnswerWait, RealtimePacer
from .realtime_options import apply_realtime_options
from .runtime import FAULT_FOREIGN_CLOCK, FAULT_OVERRUN
from .sensing_parameters import sensors_from
from .step_timing import StepTiming
from .surface_stream import SurfaceStream
from .timebase import stamp_parts, to_stamp
from .uniqueness import UniqueNameGuard
from .wire import checked_codec

#: wall period of the plant's watch timer [s]: start-up, lockstep timeouts and resends, the end of
#: a run
WATCH_PERIOD = 0.02


class PlantNode(PlantLifecycle, PlantInputs, Node):
    """Thin ROS adapter around :class:`drill_plant.runtime.PlantRuntime`."""

    def __init__(self) -> None:
        super().__init__("drill_plant")
        p = declare_parameters(self, PARAMETERS)
        self.cfg = p
        validate(p)
        self.rt = build_runtime(p)
        period = self.rt.control_period
        self.lockstep = p["clock_mode"] == "lockstep"
        self.pacer = RealtimePacer(period / p["real_time_factor"])
        self.deadline = AnswerDeadline(
            (self.rt.watchdog.command_timeout + 0.5 * period) / p["real_time_factor"])
        self.wait = AnswerWait(p["lockstep_timeout"], p["lockstep_resend"],
                               p["max_lockstep_timeouts"])
        #: lockstep: each step's answer time and the plant's own work, by its own clock
        self.step_timing = StepTiming()
        #: when the plant first looked at the command received last [s, monotonic]
        self._command_seen = 0.0
        self._throttle = {k: LogThrottle(5.0 if k == "plants" else 1.0)
                          for k in ("plants", "spoofed", "premature", "rejected", "overrun")}
        self.duration = float(p["duration"])
        self.expected_states = int(round(self.duration / period)) + 1 if self.duration else 0
        self.recorder = p["recorder"]
        self.done = False
        self.exit_code = 0

        #: the state, the clock and the commands packed and unpacked without Python messages
        #: (.wire)
        self.state_wire = checked_codec(DrillState, _sample_state())
        self.clock_wire = checked_codec(Clock, Clock(clock=TimeMsg(sec=1, nanosec=2)))
        self.command_wire = checked_codec(TorqueCommand, TorqueCommand(
            controller=self.rt.active_controller, torque=1.0, state_sequence=3))
        self.state_pub = self.create_publisher(DrillState, "/drill/state", STREAM_QOS)
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS,
                                               event_callbacks=quiet_publisher())
        # the record path: the same bytes, durable, for the recorder alone (drill_plant.qos)
        self.record_pubs = {topic: self.create_publisher(
            typ, RECORD_TOPICS[topic], RECORD_STREAM_QOS, event_callbacks=quiet_publisher())
                            for topic, typ in (("/drill/state", DrillState), ("/clock", Clock),
                                               ("/drill/torque_cmd", TorqueCommand))}
        self.surface = SurfaceStream(self, sensors_from(p)) if p["publish_surface"] else None
        self.active_pub = self.create_publisher(String, "/drill/active_controller", LATCHED_QOS,
                                                event_callbacks=quiet_publisher())
        self.status_pub = self.create_publisher(RunStatus, "/drill/run_status", LATCHED_QOS,
                                                event_callbacks=quiet_publisher())
        # the command subscription carries its content filter (.command_guard) from the start, or
        # from when a lockstep plant first needs it (filter_if_needed)
        self.cmd_sub = self.create_subscription(
            TorqueCommand, "/drill/torque_cmd", self.on_command, CONTROL_QOS,
            content_filter_options=command_filter([self.rt.active_controller])
            if filtered_from_start(p["command_filter"], self.lockstep) else None,
            event_callbacks=SubscriptionEventCallbacks(matched=self.on_command_writers), raw=True)
        #: what the loop waits for without the executor (drill_plant.hot_path): in lockstep the
        #: answer to the state out, in realtime the next step's due time
        self.hot_path = HotSubscription(
            self.cmd_sub, self.context,
            active=lambda: self.wait.awaiting and self._phase == RunStatus.STATE_RUNNING,
            take=self._take_received_commands) if self.lockstep else PacedSteps(
            self.pacer.due, self.on_realtime_tick, self._paced, self.pacer.wall_period)
        self.create_subscription(Float64, "/drill/wob", self.on_wob, CONTROL_QOS,
                                 event_callbacks=quiet_subscription())
        if self.recorder:
            self.create_subscription(RecorderStatus, "/drill/recorder_status",
                                     self.on_recorder_status, LATCHED_QOS,
                                     event_callbacks=quiet_subscription())
        self.create_service(SwitchController, "/drill/switch_controller", self.on_switch)
        self.create_service(SetWeightOnBit, "/drill/set_weight_on_bit", self.on_set_wob)
        self.create_service(Trigger, "/drill/start", self.on_start)

        self._phase = RunStatus.STATE_WAITING
        self._created_wall = time.monotonic()
        self._start_allowed = not p["wait_for_start"]
        self._start_wall = self._created_wall
        self._blocked_since: float | None = None  # lockstep: waiting for the recorder
        self._warned_blocked = False
        self._final_deadline: float | None = None  # after the last state
        self._final_answered = False
        self._switch_pending: tuple[str, float, int] | None = None
        self._fallback_logged = False
        self.gate = RecorderGate(self.recorder, p["recorder_window"], self.lockstep,
                                 time.monotonic())
        self.guard = CommandGuard(lambda: ((e.endpoint_gid, e.node_name) for e in
                                           self.get_publishers_info_by_topic("/drill/torque_cmd")))
        self._last_graph_check = 0.0
        #: nodes other than this plant that publish /clock (checked with the graph, once a second)
        self._foreign_clock: list[str] = []
        self._first_state_wall = time.monotonic()
        self._published_ns = 0
        #: the last state's bytes (a lockstep resend sends them again)
        self._last_state: bytes | None = None
        #: the command received last, until it is written to the record path (PlantInputs)
        self._command_to_record: bytes | None = None
        self._resent_state = -1
        #: realtime: the clock starts when the active controller has answered state 0
        self._first_answer_pending = False
        self._guard = UniqueNameGuard(self, "drill_plant", self.on_duplicate)
        self.create_timer(WATCH_PERIOD, self.on_watch)
        if not self.lockstep:
            self._realtime_timer = self.create_timer(period / p["real_time_factor"],
                                                     self.on_realtime_timer)
        self.publish_status(RunStatus.STATE_WAITING, "waiting for the active controller"
                            + (f" and recorder {self.recorder!r}" if self.recorder else ""))
        self.get_logger().info(describe(p, self.rt))
        # last: the options see every start-up object (gc freeze) and hold for the whole run
        applied, refused = apply_realtime_options(cpu_affinity(p), p["realtime_priority"],
                                                  p["gc"])
        for line in applied:
            self.get_logger().info(f"realtime option: {line}")
        for line in refused:
            self.get_logger().warning(f"realtime option: {line}")

    def publish_status(self, phase: int, reason: str = "") -> None:
        """Publish the run's phase with its reason, last sequence and counters (latched)."""
        self._phase = phase
        msg = RunStatus(state=phase, reason=reason, last_sequence=self.rt.k,
                        expected_states=self.expected_states,
                        counters=json.dumps(self.rt.counters))
        msg.header.stamp = to_stamp(self.rt.time)
        self.status_pub.publish(msg)

    def begin_cycle(self) -> None:
        """Apply due events and publish state k (unless the recorder is too far behind)."""
        if self.lockstep and self.gate.behind(self.rt.k):
            self._blocked_since = self._blocked_since or time.monotonic()
            return
        self._blocked_since = None
        for kind, value in self.rt.apply_due_events():
            if kind == "switch":
                self.deadline.clear()
                self._update_filter()
                self._switch_pending = (value, time.monotonic(), self.rt.k)
                self.get_logger().info(
                    f"controller {value!r} active from t = {self.rt.time:.3f} s")
                self.active_pub.publish(String(data=value))
            else:
                self.get_logger().info(f"weight on bit {value:g} N from t = {self.rt.time:.3f} s")
        if self.rt.k == 0:
            self.active_pub.publish(String(data=self.rt.active_controller))
            self._first_state_wall = time.monotonic()
        self.publish_state()
        self.wait.sent(time.monotonic())

    def end_cycle(self, timed_out: bool = False, silent: bool | None = None) -> None:
        """Integrate [t_k, t_k+1) and start the next cycle (``silent``: the realtime watchdog's
        verdict)."""
        self.wait.done(timed_out)
        try:
            self.rt.advance(timed_out, silent)
        except FloatingPointError as exc:
            self.finish(RunStatus.STATE_FAILED, f"{exc}; state held", 1)
            return
        if self.rt.in_fallback and not self._fallback_logged:
            # when the last answer was taken, not its stamp: a starved controller's answers arrive
            # late
            self.get_logger().warning(
                f"no valid command from {self.rt.active_controller!r} since t = "
                f"{self.rt.last_command_time:.3f} s (it answered state {self.rt.last_answered} "
                f"last): fallback {self.rt.watchdog.fallback!r} ({self.rt.applied_torque:g} N m) "
                f"from t = {self.rt.time:.3f} s")
            self._fallback_logged = True
        elif not self.rt.in_fallback and self._fallback_logged:
            self.get_logger().info(
                f"commands from {self.rt.active_controller!r} again: normal operation")
            self._fallback_logged = False
        if self.duration and self.rt.time >= self.duration - 1e-9:
            self.publish_state()
            wall = time.monotonic() - self._first_state_wall
            timing = f"; {self.step_timing.describe()}" if self.lockstep else ""
            self.get_logger().info(f"duration {self.duration:g} s reached: {self.rt.k} steps in "
                                   f"{wall:.3f} s wall ({self.rt.k / wall:.1f} steps/s){timing}")
            # the record must end with the last state and its answer: wait for both (bounded)
            self._final_deadline = time.monotonic() + self.cfg["final_timeout"]
            self._final_answered = False
            return
        self.begin_cycle()

    def publish_state(self) -> None:
        """Publish the state of this step, then what only watches it: the clock, the record path,
        the surface reading, and the record of the command that ended the last step.

        The state is written first: the controller's answer is the next step's critical path, and
        the plant does the rest while the controller computes (a lockstep step is the two sides'
        work one after the other).
        """
        rt = self.rt
        angles, velocities = rt.measurement()
        sec, nanosec = stamp_parts(rt.time)
        data = self.state_wire.encode(self.state_wire.Fields(
            header_stamp_sec=sec, header_stamp_nanosec=nanosec, header_frame_id="drill_string",
            sequence=rt.k, angles=angles.tolist(), velocities=velocities.tolist(),
            table_speed=float(velocities[0]), bit_speed=float(velocities[-1]),
            bit_torque=rt.bit_torque(), weight_on_bit=float(rt.weight_on_bit),
            commanded_torque=rt.commanded_torque, applied_torque=rt.applied_torque,
            friction_phase=rt.phase, active_controller=rt.active_controller,
            faults=rt.take_faults() | (FAULT_FOREIGN_CLOCK if self._foreign_clock else 0)))
        self._last_state = data
        # this host's clock only: an answer this host received before the state was out is
        # premature (a sender's source timestamp is another host's clock and is never compared with
        # ours)
        self._published_ns = time.time_ns()
        self.state_pub.publish(data)
        written = time.monotonic()
        if self.lockstep:
            self.step_timing.state_written(written)
        else:
            self.pacer.wrote(written)
            self.deadline.sent(rt.k, written)
        self.record_received_command()
        self.record_pubs["/drill/state"].publish(data)
        clock = self.clock_wire.encode((sec, nanosec))
        self.clock_pub.publish(clock)
        self.record_pubs["/clock"].publish(clock)
        if self.surface is not None:
            self.surface.publish(deserialize_message(data, DrillState))

    def _update_filter(self) -> None:
        """Filter: the active controller and every controller a scheduled switch will activate."""
        names = [self.rt.active_controller] + self.rt.scheduled_controllers()
        self.cmd_sub.set_content_filter(*filter_expression(names))

    def filter_if_needed(self, writers_matched: int, controller: str | None = None) -> None:
        """Put the content filter on a command subscription created without it, once it is
        needed (:func:`.command_guard.needs_filter`); it stays on for the run."""
        allowed = (self.rt.active_controller, *self.rt.scheduled_controllers())
        if self.cmd_sub.is_cft_enabled or not needs_filter(writers_matched, controller, allowed):
            return
        self._update_filter()
        why = (f"{writers_matched} command writers matched" if writers_matched > 1
               else f"a command from {controller!r}")
        self.get_logger().info(f"command filter on ({why}): only {', '.join(allowed)} reach the "
                               "plant's queue")

    def on_command_writers(self, info) -> None:
        """A command writer matched or left the command subscription."""
        self.filter_if_needed(info.current_count)

    # -- recorder -----------------------------------------------------------
    def on_recorder_status(self, msg: RecorderStatus) -> None:
        """The recorder's progress: a lockstep plant held by its recorder goes on once it caught
        up."""
        if self.gate.update(msg, time.monotonic()) and self._blocked_since is not None \
                and not self.gate.behind(self.rt.k):
            self.begin_cycle()

    def _paced(self) -> bool:
        """The run's steps are paced by the node's loop (:class:`.hot_path.PacedSteps`)."""
        return (self._phase == RunStatus.STATE_RUNNING and self._final_deadline is None
                and not self._first_answer_pending and self.pacer.started)

    def on_realtime_timer(self) -> None:
        """The realtime timer: starts the pacer; once it has, the steps are the loop's
        (``run_node``) and the timer stops."""
        if self._paced():
            self._realtime_timer.cancel()
            return
        self.on_realtime_tick()

    def on_realtime_tick(self) -> None:
        """The realtime timer: at most one step per wall period; an overrun is counted, not caught
        up."""
        if (self._phase != RunStatus.STATE_RUNNING or self._final_deadline is not None
            or self._first_answer_pending):
            return
        now = time.monotonic()
        if not self.pacer.started:
            self.pacer.start(now)
            return
        # one step per wall period: a late plant never catches up in a burst; it reports the
        # overrun
        tick = self.pacer.tick(now)
        if not tick.step:
            return
        if tick.overrun:
            self._on_overrun(tick)
            if self._phase != RunStatus.STATE_RUNNING:
                return
            # while the plant stalled it received nothing: the answers out are judged from now on
            self.deadline.forgive(now)
        self._take_received_commands()
        # the controller is judged by the wall time its oldest unanswered state has been out, the
        # plant's own stalls left out
        self.end_cycle(silent=self.deadline.late(self.rt.last_answered, now))

    def _on_overrun(self, tick) -> None:
        """Count, flag and log an overrun; with the fail policy, end the run past max_overruns."""
        self.rt.counters.update(self.pacer.counters())
        self.rt.faults |= FAULT_OVERRUN
        # at most once a second: a log line costs a period at 1 kHz
        if self._throttle["overrun"]():
            self.get_logger().warning(self.pacer.describe(tick, self.rt.time,
                                                          self.rt.control_period))
        if self.cfg["overrun_policy"] == "fail" and self.pacer.overruns > self.cfg["max_overruns"]:
            self.finish(RunStatus.STATE_FAILED,
                        f"overrun at t = {self.rt.time:.3f} s ({tick.lag * 1e3:.1f} ms late; "
                        f"{self.pacer.overruns} overrun(s), max_overruns "
                        f"{self.cfg['max_overruns']}; overrun_policy fail)", 1)


def _sample_state() -> DrillState:
    """A state of the plant's kind, for :func:`.wire.checked_codec`."""
    msg = DrillState(sequence=7, table_speed=1.5, bit_speed=-0.25, friction_phase=2,
                     active_controller="smc3", faults=3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.header.frame_id = "drill_string"
    msg.angles, msg.velocities = [0.5, 1.0, 2.0], [0.25, 0.5, 1.0]
    return msg


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_plant plant``."""
    return run_node(PlantNode, "plant", (ParameterError, ValueError), done=lambda node: node.done,
                    argv=argv)


if __name__ == "__main__":
    sys.exit(main())

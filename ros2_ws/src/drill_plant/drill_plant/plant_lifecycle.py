"""The plant node's run lifecycle: start-up, the watch timer, the end of a run.

:class:`PlantLifecycle` is a part of :class:`drill_plant.plant_node.PlantNode` (its base class),
kept apart so that the node reads as wiring. The watch timer (every 20 ms of wall time) starts a
run once its controller (and recorder) are matched, runs the lockstep wait with its timeouts and
identical resends (:class:`drill_plant.pacing.AnswerWait`), watches the recorder gate and the
graph (another plant, another ``/clock``), and ends the run once the final status is acknowledged.
The attributes it uses are the node's.
"""
from __future__ import annotations

import time

from rclpy.duration import Duration

from drill_msgs.msg import RunStatus

from .graph_view import controller_running, other_clock_writers, other_plants, readers_pending


class PlantLifecycle:
    """The plant node's start-up, watch-timer and end-of-run methods (module docstring)."""

    def finish(self, phase: int, reason: str, exit_code: int) -> None:
        """End the run: last status out, then stop spinning (once the recorder has the status)."""
        log = self.get_logger().error if exit_code else self.get_logger().info
        log(f"run {'failed' if exit_code else 'completed'}: {reason}; counters {self.rt.counters}")
        self.exit_code = exit_code
        self.publish_status(phase, reason)
        self._final_deadline = None
        self._closing_deadline = time.monotonic() + self.cfg["final_timeout"]

    def _closed(self) -> bool:
        """After finish(): the final status is acknowledged by whoever must have it."""
        if self.recorder and not (self.gate.status and self.gate.status.run_finished):
            return time.monotonic() > self._closing_deadline
        return self.status_pub.wait_for_all_acked(Duration(seconds=0.5))

    def _ready(self) -> str | None:
        """Why the run cannot start yet (None: ready)."""
        if time.monotonic() - self._created_wall < self.cfg["discovery_time"]:
            return "listening to the graph"
        name = self.rt.active_controller
        if not controller_running(self, name):
            return f"controller {name!r} not matched"
        if why := readers_pending(self, self.cfg["wait_for_readers"], self.state_pub,
                                  self.surface):
            return why
        if self.recorder:
            st = self.gate.status
            if st is None:
                return f"recorder {self.recorder!r} not matched"
            # the recorder reads the record path, which only this plant publishes
            if st.state_publishers < 1 or st.command_publishers < 1:
                return f"recorder {self.recorder!r} not matched to the record path yet"
        return None

    def on_watch(self) -> None:
        """The watch timer: start-up, the lockstep wait and its resends, the end of a run."""
        now = time.monotonic()
        if self._phase in (RunStatus.STATE_COMPLETED, RunStatus.STATE_FAILED):
            self.done = self.done or self._closed()
            return
        if self._phase == RunStatus.STATE_WAITING:
            # a fast lockstep run may end before the next graph check
            self._check_clock_publishers()
            self._try_start(now)
            return
        if self._final_deadline is not None:
            self._check_final(now)
            return
        if (self._blocked_since is not None and not self._warned_blocked
            and now - self._blocked_since > 2.0):
            self._warned_blocked = True  # once per run: what the recorder has, for a failure's log
            self.get_logger().warning(f"state {self.rt.k} waits for {self.gate.describe()}; this "
                                      f"plant matches {self.cmd_sub.get_publisher_count()} "
                                      "command publisher(s) and knows "
                                      f"{self.count_publishers('/drill/torque_cmd')}")
        if (self._blocked_since is not None
            and now - self.gate.progress_wall > self.cfg["recorder_timeout"]):
            self.finish(RunStatus.STATE_FAILED,
                        f"recorder {self.recorder!r} stopped at state {self.gate.last_state} (no "
                        f"progress for {self.cfg['recorder_timeout']:g} s)",
                        1)
            return
        if self._first_answer_pending and now - self.wait.since > self.cfg["start_timeout"]:
            self.get_logger().warning(f"no answer to state 0 from {self.rt.active_controller!r} "
                                      f"within {self.cfg['start_timeout']:g} s: the realtime "
                                      "clock starts anyway")
            self._first_answer_pending, self._start_wall = False, now
        verdict = self.wait.decide(now, self.lockstep, self._first_answer_pending)
        if verdict == "fail":
            limit = self.cfg["max_lockstep_timeouts"]
            self.finish(RunStatus.STATE_FAILED,
                        f"no answer from {self.rt.active_controller!r} to {limit} consecutive "
                        f"states (to state {self.rt.k}, {self.cfg['lockstep_timeout']:g} s each; "
                        "max_lockstep_timeouts)", 1)
            return
        if verdict == "timeout":
            self.end_cycle(timed_out=True)
        elif verdict == "resend":
            # the same message again: a controller answers a repeated state with its cached answer
            self._resent_state = self.rt.k
            self.rt.counters["states_resent"] = self.rt.counters.get("states_resent", 0) + 1
            self.state_pub.publish(self._last_state)
            if self.surface is not None:
                self.surface.resend()
        if now - self._last_graph_check > 1.0:
            self._last_graph_check = now
            if other_plants(self) and self._throttle["plants"]():
                self.get_logger().error("another plant publishes /drill/state in this domain")
            self._check_clock_publishers()

    def _check_clock_publishers(self) -> None:
        """Flag every state while another node publishes /clock: this plant is the run's only
        clock."""
        foreign = other_clock_writers(self)
        if foreign and foreign != self._foreign_clock:
            self.rt.counters["foreign_clock_publishers"] = len(foreign)
            self.get_logger().error(f"/clock is also published by {foreign}: states are flagged "
                                    f"FAULT_FOREIGN_CLOCK while it is")
        elif not foreign and self._foreign_clock:
            self.get_logger().info("/clock has no other publisher again")
        self._foreign_clock = foreign

    def on_duplicate(self, why: str) -> None:
        """This plant is the later of two in the domain: it steps aside (exit 2)."""
        why = f"{why}: a second plant would publish a second /drill/state stream; refusing to run"
        if self._phase == RunStatus.STATE_WAITING:
            self.get_logger().error(why)
            self.exit_code, self.done = 2, True
        elif self._phase == RunStatus.STATE_RUNNING:
            self.finish(RunStatus.STATE_FAILED, why, 2)

    def _try_start(self, now: float) -> None:
        if not self._start_allowed:
            return
        why = self._ready()
        if why is not None:
            if now - self._start_wall <= self.cfg["start_timeout"]:
                return
            if self.recorder and why.startswith("recorder"):
                self.finish(RunStatus.STATE_FAILED, f"{why} after {self.cfg['start_timeout']:g} s",
                            1)
                return
            self.get_logger().warning(
                f"starting without a match: {why} after {self.cfg['start_timeout']:g} s")
        self._phase = RunStatus.STATE_RUNNING
        self.publish_status(RunStatus.STATE_RUNNING)
        self._start_wall = time.monotonic()
        # graph discovery is not data flow: in realtime the clock starts once state 0 is answered
        # (sent again, identical, until then), so a slow match never becomes a fallback at start
        self._first_answer_pending = not self.lockstep
        self.begin_cycle()

    def _check_final(self, now: float) -> None:
        k = self.rt.k
        recorded = not self.recorder or self.gate.has(k, self._final_answered)
        if self._final_answered and recorded:
            self.finish(RunStatus.STATE_COMPLETED,
                        f"duration {self.duration:g} s reached, {k + 1} states", 0)
        elif now > self._final_deadline:
            if not recorded:
                self.finish(RunStatus.STATE_FAILED,
                            f"recorder {self.recorder!r} confirmed state "
                            f"{self.gate.last_state} and answer "
                            f"{self.gate.answered()} of {k} within "
                            f"{self.cfg['final_timeout']:g} s", 1)
            else:
                self.get_logger().warning(
                    f"no answer to the last state {k} within {self.cfg['final_timeout']:g} s")
                self.finish(RunStatus.STATE_COMPLETED,
                            f"duration {self.duration:g} s reached, {k + 1} states (last state "
                            "unanswered)", 0)

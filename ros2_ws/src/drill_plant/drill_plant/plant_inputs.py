"""What the plant node receives: torque commands, WOB steps, start and switch requests.

:class:`PlantInputs` is a part of :class:`drill_plant.plant_node.PlantNode` (its base class),
kept apart so that the node reads as wiring: each handler hands the request to a ROS-free part
(:mod:`.runtime` takes commands, WOB steps and switches; :mod:`.command_guard` says which
commands count; :mod:`.requests` why a switch is refused) and logs what was refused. The
attributes it uses are the node's (``rt``, ``cmd_sub``, ``guard``, ``record_pubs``, ...).
"""
from __future__ import annotations

import math
import time

from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from drill_msgs.msg import RunStatus
from drill_msgs.srv import SetWeightOnBit, SwitchController

from .command_guard import premature
from .graph_view import controller_running, unmatched
from .requests import switch_refusal
from .timebase import to_nanoseconds


class PlantInputs:
    """The plant node's subscription and service callbacks (module docstring)."""

    def _take_received_commands(self, most: int = 64) -> None:
        """Read the commands that arrived before this step, as a real-time target samples its
        inputs at the start of a period: an answer waiting behind the plant's own timer is not
        late."""
        for _ in range(most):
            with self.cmd_sub.handle:
                taken = self.cmd_sub.handle.take_message(self.cmd_sub.msg_type, self.cmd_sub.raw)
            if taken is None:
                return
            self.on_command(*taken)

    def on_command(self, data: bytes, info) -> None:
        """A torque command: recorded, and taken if it is the active controller's answer to the
        state out (sender, sequence, stamp checked).

        The record has every command the plant received, as received: written on return, or, when
        the command ends a lockstep step, just after the next state (:meth:`publish_state`), so
        that the state the controller waits for goes out first.
        """
        self._command_seen = time.monotonic()
        self._command_to_record = data
        try:
            self._judge_command(data, info)
        finally:
            self.record_received_command()

    def record_received_command(self) -> None:
        """Write the command received last to the record path, if it is not written yet."""
        if self._command_to_record is not None:
            data, self._command_to_record = self._command_to_record, None
            self.record_pubs["/drill/torque_cmd"].publish(data)

    def _judge_command(self, data: bytes, info) -> None:
        """Take the command if it is the active controller's answer to the state out."""
        try:
            msg = self.command_wire.decode(data)
        except ValueError as exc:
            if self._throttle["rejected"]():
                self.get_logger().warning(f"command rejected: unreadable ({exc})")
            return
        rt = self.rt
        if msg.controller != rt.active_controller:
            # the content filter's update is not instantaneous, and a lockstep plant may not have
            # it yet
            rt.counters["commands_ignored"] += 1
            self.filter_if_needed(0, msg.controller)
            return
        if self._phase != RunStatus.STATE_RUNNING:
            return
        gid = info.get("publisher_gid") if info else None
        sender = self.guard.sender(bytes(gid["data"]) if gid else None)
        if gid and sender != msg.controller:
            reason = rt.reject_spoofed(msg.controller, sender or "<not in the graph>")
            # each once, then once a second at most
            if self.guard.first_impostor(msg.controller, sender):
                self.get_logger().warning(f"command rejected: {reason} (first from this sender)")
            elif self._throttle["spoofed"]():
                self.get_logger().warning(
                    f"command rejected: {reason} ({rt.counters['commands_spoofed']} so far)")
            return
        stamp_ns = msg.header_stamp_sec * 1_000_000_000 + msg.header_stamp_nanosec
        if premature(msg.state_sequence, rt.k, stamp_ns,
                     to_nanoseconds(rt.time), info.get("received_timestamp") if info else None,
                     self._published_ns):
            reason = rt.reject_premature(msg.state_sequence)
            if self._throttle["premature"]():
                self.get_logger().warning(f"command rejected: {reason}")
            return
        if self._final_deadline is not None:
            self._final_answered = self._final_answered or msg.state_sequence == rt.k
            return
        if msg.state_sequence == rt.last_answered == self._resent_state:
            # the answer to our own resend of a state already answered: expected, not an attack
            return
        reason = rt.submit_command(msg.torque, msg.controller,
                                   msg.header_stamp_sec + msg.header_stamp_nanosec * 1e-9,
                                   msg.state_sequence, exact=self.lockstep)
        if reason is not None:
            if (not reason.startswith("answer to state") or "not yet" in reason
                or "second" in reason) \
                    and self._throttle["rejected"]():
                self.get_logger().warning(f"command rejected: {reason}")
            return
        if self._switch_pending and self._switch_pending[0] == msg.controller:
            name, t0, k0 = self._switch_pending
            self._switch_pending = None
            self.get_logger().info(
                f"switch to {name!r} completed: first command {(time.monotonic() - t0) * 1e3:.2f} "
                f"ms after the boundary, answering state {msg.state_sequence} (switch state {k0})")
        if self._first_answer_pending and msg.state_sequence == 0:
            self._first_answer_pending, self._start_wall = False, time.monotonic()
            self.get_logger().info(
                f"state 0 answered by {msg.controller!r}: realtime clock started")
        if self.lockstep and self.wait.awaiting:
            self.step_timing.answer_seen(self._command_seen)
            self.end_cycle()

    def on_wob(self, msg: Float64) -> None:
        """A WOB step on ``/drill/wob`` [N], from the next step; refused with a log line if
        invalid."""
        if (reason := self.rt.request_wob(msg.data)) is not None:
            self.get_logger().warning(
                f"/drill/wob rejected: {reason} ({self.rt.counters['wob_rejected']} so far)")

    def on_set_wob(self, req: SetWeightOnBit.Request, res: SetWeightOnBit.Response):
        """``/drill/set_weight_on_bit``: a WOB step [N] at ``at_time`` [s] (now when not after it).
        """
        # a time not after the present means the next step; a non-finite or absurd one is refused
        at = None if math.isfinite(req.at_time) and req.at_time <= self.rt.time else req.at_time
        reason = self.rt.request_wob(req.weight_on_bit, at)
        res.ok, res.message = (reason is None, reason
                               or f"WOB {req.weight_on_bit:g} N at t = {at or self.rt.time:g} s")
        if reason:
            self.get_logger().warning(f"set_weight_on_bit rejected: {reason}")
        return res

    def on_start(self, req: Trigger.Request, res: Trigger.Response):
        """``/drill/start``: let a ``wait_for_start`` plant begin once its controller is matched.
        """
        if self._start_allowed:  # else the start-up wait (and its timeout) counts from now
            res.success = False
            res.message = ("already started" if self._phase != RunStatus.STATE_WAITING
                           else "already starting (waiting for the controller to match)")
        else:
            self._start_allowed, self._start_wall = True, time.monotonic()
            res.success, res.message = True, "starting once the active controller is matched"
        return res

    def on_switch(self, req: SwitchController.Request, res: SwitchController.Response):
        """``/drill/switch_controller`` (ros2_control's SwitchController semantics): activate at a
        cycle boundary, or refuse with the reason."""
        rt = self.rt
        reason = switch_refusal(req.activate_controller, req.deactivate_controller,
                                rt.active_controller,
                                req.strictness == SwitchController.Request.STRICT, req.activate_at,
                                lambda name: controller_running(self, name),
                                self.get_node_names().count,
                                lambda _name: unmatched(self, self.state_pub, self.cmd_sub))
        if reason is None:
            t = rt.request_switch(req.activate_controller, req.activate_at)
            self._update_filter()  # the incoming controller's commands pass before its boundary
            res.ok, res.switch_time = True, t
            res.message = f"{req.activate_controller!r} active from t = {t:.3f} s"
        else:
            res.ok, res.message = False, reason
            self.get_logger().warning(f"switch refused: {reason}")
        res.active_controller = rt.active_controller
        return res

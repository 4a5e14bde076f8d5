"""Live view: ``ros2 run drill_tools live [--port 8765] [--host 127.0.0.1]``.

Bridges the running graph to a Foxglove WebSocket server (subprotocol
``foxglove.sdk.v1``, from ``foxglove-sdk``): open ``ws://127.0.0.1:8765`` in the
Foxglove app or Lichtblick and load ``layouts/drill_foxglove_layout.json`` (share/drill_tools). The
channels and their JSON are defined in :mod:`drill_tools.live_view`; the server
clock is the simulated time. A client may publish a WOB step on ``/drill/wob``
and a controller switch on ``/drill/switch_controller`` (JSON): they go to the
plant's ``/drill/set_weight_on_bit`` and ``/drill/switch_controller`` services,
which validate them as for any caller. Requests go to the plant one at a time, in
the order received; at most ``MAX_PENDING_REQUESTS`` wait, one more is dropped.
Every request gets one answer (``applied``, ``refused`` with the reason, or
``dropped``), shown to the client as a status message, logged, and sent on
``/drill/live/requests``.
"""
from __future__ import annotations

import argparse
import json
import math
import queue
import sys
import time
from collections import Counter, deque

from rcl_interfaces.msg import ParameterEvent, ParameterType
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message
from rclpy.time import Time
from std_msgs.msg import String

from drill_msgs.msg import DrillState, RunStatus, TorqueCommand
from drill_msgs.srv import SetWeightOnBit, SwitchController
from drill_plant.node_main import ConfigurationError, run_node
from drill_plant.qos import LATCHED_QOS, quiet_subscription
from foxglove.websocket import ServerListener
from drill_plant.tool_main import tool_description

from . import live_view as view

#: how often the control streams' queues are read [s, wall]
POLL_PERIOD = 0.01
#: how often a change of the streams' matched publishers is looked for and logged [s, wall]
MATCH_REPORT_PERIOD = 0.1
#: their depth: what arrives between two polls, with margin (2.5 s of a 100 Hz plant)
STREAM_READ_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=256,
                             reliability=ReliabilityPolicy.BEST_EFFORT)
#: shortest simulated interval between two server-time broadcasts [s]
TIME_BROADCAST_PERIOD = 0.02


class LiveNode(Node):
    """Thin ROS adapter: subscriptions -> :mod:`live_view` JSON -> Foxglove channels, client
    publishes -> services."""

    def __init__(self, host: str, port: int, max_rate: float = 120.0) -> None:
        # every entity is visited at each executor wait; a viewer has no parameters to serve
        super().__init__("drill_live", start_parameter_services=False)
        import foxglove
        from foxglove.websocket import Capability
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._wake = self.create_guard_condition(self._serve_inbox)
        self.channels = {topic: foxglove.Channel(topic, message_encoding="json",
                                                 schema=foxglove.Schema(
            name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()))
            for topic, schema in view.CHANNELS.items()}
        self._stream_node = None
        try:
            self.server = foxglove.start_server(
                name="drill_live", host=host, port=port,
                capabilities=[Capability.ClientPublish, Capability.Time],
                supported_encodings=["json"],
                server_listener=_ClientEvents(self._inbox, self._wake))
        except RuntimeError as exc:  # FoxgloveError: address in use, host not local, ...
            raise ConfigurationError(f"cannot serve on {host}:{port}: "
                                     f"{str(exc).split(': ', 1)[-1]}") from None
        self.url = f"ws://{host}:{self.server.port}"
        self.get_logger().info(
            f"Foxglove WebSocket server on {self.url} (subprotocol foxglove.sdk.v1)")

        self.sim_ns = 0  # simulated time of the newest state: the log time of what has no stamp
        self._limiters = {stream: view.RateLimiter(max_rate) for stream in view.STREAM_CHANNELS}
        self.received: Counter[str] = Counter()
        self.forwarded: Counter[str] = Counter()
        self._last_broadcast = -math.inf
        self._last_index = -math.inf
        self._last_wob: tuple[float, float] | None = None  # (time sent, value)
        self.window = view.StickSlipWindow()
        self.active = ""
        self.target_speed = math.nan
        self._target_pending = False
        self._client_channels: dict[tuple[int, int], tuple[str, str]] = {}
        self._service_clients = {name: self.create_client(typ, name) for typ, name in (
            (SetWeightOnBit, "/drill/set_weight_on_bit"),
            (SwitchController, "/drill/switch_controller"))}
        self._param_clients: dict[str, object] = {}
        #: requests waiting for the plant, oldest first (topic, request, parsed, queued at), and
        #: the one in flight (future, client, topic, request, sent at)
        self._pending: deque = deque()
        self._in_flight: tuple | None = None
        self.create_timer(0.1, self._expire_request)

        # the control streams are subscribed only while a client watches a channel made from them:
        # an unwatched live view adds no reader to the loop's writers. They are read by a poll
        # timer from a node that is never spun: a fast lockstep run costs the view a raw take per
        # message, not an executor round per message.
        self._watchers: Counter[str] = Counter()
        self._streams: dict[str, object] = {}
        self._stream_node = rclpy.create_node("drill_live_streams", context=self.context,
                                              start_parameter_services=False)
        self._poll_timer = None
        self._matched: dict[str, int] = {}  # publishers each read stream is matched to
        self.create_subscription(String, "/drill/active_controller", self.on_active, LATCHED_QOS,
                                 event_callbacks=quiet_subscription())
        self.create_subscription(RunStatus, "/drill/run_status", self.on_run_status, LATCHED_QOS,
                                 event_callbacks=quiet_subscription())
        self.create_subscription(ParameterEvent, "/parameter_events", self.on_parameter_event,
                                 qos_profile_parameter_events,
                                 event_callbacks=quiet_subscription())
        self.create_timer(1.0, self._ask_target)
        self.create_timer(MATCH_REPORT_PERIOD, self._report_matches)

    # -- graph -> clients ---------------------------------------------------------------------
    def _update_streams(self) -> None:
        for stream, typ in (("/drill/state", DrillState), ("/drill/torque_cmd", TorqueCommand),
                            ("/drill/state_estimate", DrillState)):
            watched = any(self._watchers[ch] > 0 for ch in view.STREAM_CHANNELS[stream])
            if watched and stream not in self._streams:
                self._streams[stream] = self._stream_node.create_subscription(
                    typ, stream, lambda _msg: None, STREAM_READ_QOS, raw=True,
                    event_callbacks=quiet_subscription())
                self.get_logger().info(f"reading {stream}: a client watches it")
                self._log_stream(stream)
            elif not watched and stream in self._streams:
                self._stream_node.destroy_subscription(self._streams.pop(stream))
                self._matched.pop(stream, None)
                self.get_logger().info(f"stopped reading {stream}: no client watches it")
                self._log_stream(stream)
                if stream == "/drill/state":
                    # a gap in the stream: the window starts anew
                    self.window = view.StickSlipWindow()
        if self._streams and self._poll_timer is None:
            self._poll_timer = self.create_timer(POLL_PERIOD, self._poll)
        elif not self._streams and self._poll_timer is not None:
            self.destroy_timer(self._poll_timer)
            self._poll_timer = None

    def _report_matches(self) -> None:
        """Log and send on ``/drill/live/streams`` each change of the publishers a read stream is
        matched to (off the polling path)."""
        for stream, sub in self._streams.items():
            if (matched := sub.get_publisher_count()) != self._matched.get(stream):
                # who starts a short run after the view reads it waits for this status
                self._matched[stream] = matched
                self.get_logger().info(f"{stream}: {matched} publisher(s) matched")
                self._log_stream(stream)

    def _log_stream(self, stream: str) -> None:
        """Send one stream's status: read or not, and the publishers its reader is matched to."""
        self._log("/drill/live/streams", {"stream": stream, "reading": stream in self._streams,
                                          "publishers": self._matched.get(stream, 0)})

    def _log(self, topic: str, message: dict, log_time: int | None = None) -> None:
        self.channels[topic].log(message, log_time=self.sim_ns if log_time is None else log_time)

    def _poll(self) -> None:
        """Take what the streams queued since the last poll; decode and send on what the rate
        allows."""
        for stream, typ, handle in (("/drill/state", DrillState, self.on_state),
                                    ("/drill/torque_cmd", TorqueCommand, self.on_command),
                                    ("/drill/state_estimate", DrillState, self.on_estimate)):
            sub = self._streams.get(stream)
            limiter = self._limiters[stream]
            while sub is not None:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    break
                self.received[stream] += 1
                # a lockstep plant runs many times faster than a screen refreshes: the messages
                # past the rate are dropped undecoded, so a fast run costs the view a raw take per
                # message
                if limiter.allow(time.monotonic()):
                    handle(deserialize_message(taken[0], typ))

    def on_state(self, msg: DrillState) -> None:
        """A state: sent to the view's state, stick-slip and WOB channels that have clients."""
        ns = Time.from_msg(msg.header.stamp).nanoseconds
        t = ns * 1e-9
        self.sim_ns = ns
        self.forwarded["/drill/state"] += 1
        self.window.add(t, msg.bit_speed)
        if t - self._last_broadcast >= TIME_BROADCAST_PERIOD or t < self._last_broadcast:
            self.server.broadcast_time(ns)
            self._last_broadcast = t
        if self.channels["/drill/state"].has_sinks():
            self._log("/drill/state", view.state_json(msg, t, self.target_speed), ns)
        if t - self._last_index >= view.STICK_SLIP_PERIOD or t < self._last_index:
            self._last_index = t
            if self.channels["/drill/stick_slip_index"].has_sinks():
                self._log("/drill/stick_slip_index", self.window.message(), ns)
        wob = msg.weight_on_bit
        if (self._last_wob is None or wob != self._last_wob[1]
                or t - self._last_wob[0] >= view.WOB_REPEAT or t < self._last_wob[0]):
            self._last_wob = (t, wob)
            self._log("/drill/weight_on_bit", {"data": view.finite_or_none(wob)}, ns)

    def on_command(self, msg: TorqueCommand) -> None:
        """A command: sent to the command channel when it has a client."""
        self.forwarded["/drill/torque_cmd"] += 1
        if self.channels["/drill/torque_cmd"].has_sinks():
            ns = Time.from_msg(msg.header.stamp).nanoseconds
            self._log("/drill/torque_cmd", view.command_json(msg, ns * 1e-9), ns)

    def on_estimate(self, msg: DrillState) -> None:
        """An observer estimate: sent to the estimate channel when it has a client."""
        self.forwarded["/drill/state_estimate"] += 1
        if self.channels["/drill/state_estimate"].has_sinks():
            ns = Time.from_msg(msg.header.stamp).nanoseconds
            self._log("/drill/state_estimate", view.estimate_json(msg, ns * 1e-9), ns)

    def on_active(self, msg: String) -> None:
        """The active controller changed: its target speed is asked for again."""
        self.active = msg.data
        self.target_speed = math.nan
        self._target_pending = False
        self._log("/drill/active_controller", {"data": msg.data})
        self._ask_target()

    def on_run_status(self, msg: RunStatus) -> None:
        """The plant's run status: sent to the view (and logged there)."""
        self._log("/drill/run_status", view.run_status_json(msg),
                  Time.from_msg(msg.header.stamp).nanoseconds)

    def on_parameter_event(self, msg: ParameterEvent) -> None:
        """A parameter event: the active controller's new ``target_speed``, for the view's
        reference."""
        if msg.node.lstrip("/") != self.active:
            return
        for p in (*msg.new_parameters, *msg.changed_parameters):
            if p.name == "target_speed" and p.value.type == ParameterType.PARAMETER_DOUBLE:
                self._set_target(self.active, p.value.double_value)

    def _ask_target(self) -> None:
        """Ask the active controller for its ``target_speed`` (again each second until it
        answers)."""
        name = self.active
        if not name or self._target_pending or math.isfinite(self.target_speed):
            return
        client = self._param_clients.get(name)
        if client is None:
            client = self._param_clients[name] = self.create_client(GetParameters,
                                                                    f"/{name}/get_parameters")
        if not client.service_is_ready():
            return
        self._target_pending = True

        def done(fut, name=name):
            self._target_pending = False
            result = fut.result()
            values = result.values if result is not None else []
            if values and values[0].type == ParameterType.PARAMETER_DOUBLE:
                self._set_target(name, values[0].double_value)
        client.call_async(GetParameters.Request(names=["target_speed"])).add_done_callback(done)

    def _set_target(self, controller: str, value: float) -> None:
        if controller != self.active:
            return
        self.target_speed = value
        self._log("/drill/target_speed",
                  {"controller": controller, "data": view.finite_or_none(value)})

    # -- clients -> graph ---------------------------------------------------------------------
    def _serve_inbox(self) -> None:
        while True:
            try:
                event = self._inbox.get_nowait()
            except queue.Empty:
                return
            kind, key = event[0], event[1]
            if kind == "watch":
                self._watchers[key] += event[2]
                self._update_streams()
                if key == "/drill/live/streams" and event[2] > 0:
                    # a status channel: a client that subscribes gets the current status
                    for stream in view.STREAM_CHANNELS:
                        self._log_stream(stream)
            elif kind == "advertise":
                topic, encoding = event[2], event[3]
                self._client_channels[key] = (topic, encoding)
                if topic not in view.CLIENT_TOPICS or encoding != "json":
                    self._report(topic, "", "refused", f"publishing on {topic} ({encoding}) is "
                                 "not accepted; accepted (JSON): "
                                 f"{', '.join(sorted(view.CLIENT_TOPICS))}")
            elif kind == "unadvertise":
                self._client_channels.pop(key, None)
            else:
                topic, encoding = self._client_channels.get(key, ("?", "?"))
                self._request(topic, encoding, event[2])

    def _request(self, topic: str, encoding: str, data: bytes) -> None:
        shown = data[:200].decode("utf-8", "replace")
        try:
            if encoding != "json":
                raise view.RequestError(f"encoding {encoding!r} is not accepted, only json")
            req = view.parse_request(topic, data)
        except view.RequestError as exc:
            self._report(topic, shown, "refused", str(exc))
            return
        if len(self._pending) >= view.MAX_PENDING_REQUESTS:
            self._report(topic, shown, "dropped", f"{len(self._pending)} requests already wait "
                         f"for the plant (limit {view.MAX_PENDING_REQUESTS}): send fewer, or wait "
                         "for the answers")
            return
        self._pending.append((topic, shown, req, time.monotonic()))
        self._send_next()

    def _send_next(self) -> None:
        """Send the oldest waiting request, once the previous one is answered (the plant's order is
        ours)."""
        while self._in_flight is None and self._pending:
            topic, shown, req, queued = self._pending[0]
            if isinstance(req, view.WobRequest):
                client = self._service_clients["/drill/set_weight_on_bit"]
                msg = SetWeightOnBit.Request(weight_on_bit=req.weight_on_bit, at_time=req.at_time)
            else:
                client = self._service_clients["/drill/switch_controller"]
                msg = SwitchController.Request(
                    activate_controller=req.activate_controller, activate_at=req.activate_at,
                    strictness=SwitchController.Request.STRICT if req.strict
                    else SwitchController.Request.BEST_EFFORT)
            if not client.service_is_ready():
                # the request waits for the plant's service (the timer tries again)
                if time.monotonic() - queued < view.SERVICE_WAIT:
                    return
                self._pending.popleft()
                self._report(topic, shown, "refused", f"no plant: {client.srv_name} is not "
                             f"available within {view.SERVICE_WAIT:g} s")
                continue
            self._pending.popleft()
            future = client.call_async(msg)
            self._in_flight = (future, client, topic, shown, time.monotonic())
            future.add_done_callback(lambda fut, flight=self._in_flight: self._answered(flight))

    def _answered(self, flight: tuple) -> None:
        if self._in_flight is not flight:
            return  # expired already, and reported
        future, client, topic, shown, _sent = flight
        self._in_flight = None
        res = future.result() if not future.cancelled() else None
        if res is None:
            self._report(topic, shown, "refused", f"{client.srv_name} failed")
        else:
            self._report(topic, shown, "applied" if res.ok else "refused",
                         res.message or ("accepted" if res.ok else "refused"))
        self._send_next()

    def _expire_request(self) -> None:
        """The request timer: a request waiting for the plant's service is sent once it is there;
        one sent and unanswered for REQUEST_TIMEOUT is refused."""
        if self._in_flight is None:
            self._send_next()
            return
        if time.monotonic() - self._in_flight[4] < view.REQUEST_TIMEOUT:
            return
        future, client, topic, shown, _sent = self._in_flight
        self._in_flight = None
        client.remove_pending_request(future)
        self._report(topic, shown, "refused",
                     f"no answer from {client.srv_name} within {view.REQUEST_TIMEOUT:g} s")
        self._send_next()

    def _report(self, topic: str, request: str, outcome: str, message: str) -> None:
        from foxglove.websocket import StatusLevel
        ok = outcome == "applied"
        text = f"{topic} {request}: {'accepted' if ok else outcome}: {message}"
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        self.server.publish_status(text, StatusLevel.Info if ok else StatusLevel.Error)
        self._log("/drill/live/requests", {"topic": topic, "request": request, "ok": ok,
                                           "outcome": outcome, "message": message})

    def destroy_node(self) -> None:
        """Destroy the stream node with this one."""
        if self._stream_node is not None:
            self._stream_node.destroy_node()
        super().destroy_node()

    def close(self) -> None:
        """Log what was forwarded of each stream and stop the WebSocket server."""
        self.get_logger().info("stopping: " + ", ".join(
            f"{stream}: {self.forwarded[stream]} of {self.received[stream]} sent on"
            for stream in self.received))
        self.server.stop()


class _ClientEvents(ServerListener):
    """The server's listener: runs on the server's thread, so it only queues and wakes the node."""

    def __init__(self, inbox: queue.SimpleQueue, wake) -> None:
        self._inbox, self._wake = inbox, wake

    def on_subscribe(self, client, channel) -> None:
        self._inbox.put(("watch", channel.topic, 1))
        self._wake.trigger()

    def on_unsubscribe(self, client, channel) -> None:
        self._inbox.put(("watch", channel.topic, -1))
        self._wake.trigger()

    def on_client_advertise(self, client, channel) -> None:
        self._inbox.put(("advertise", (client.id, channel.id), channel.topic, channel.encoding))
        self._wake.trigger()

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._inbox.put(("unadvertise", (client.id, client_channel_id)))
        self._wake.trigger()

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self._inbox.put(("data", (client.id, client_channel_id), bytes(data)))
        self._wake.trigger()


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_tools live``: the Foxglove live view (module docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--port", type=int, default=8765,
                    help="WebSocket port (0: any free port; the log names it)")
    ap.add_argument("--host", default="127.0.0.1", help="address to bind (default: loopback only)")
    ap.add_argument("--max-rate", type=float, default=120.0, metavar="HZ",
                    help="most states (each with its command) sent to clients per wall second; 0: "
                         "every state (default 120: every state of a 100 Hz realtime plant, more "
                         "than a screen shows, an even sample of a fast lockstep run)")
    args, ros_args = ap.parse_known_args(sys.argv[1:] if argv is None else argv)
    if not 0 <= args.port <= 65535:
        print(f"live: --port must be in [0, 65535], got {args.port}", file=sys.stderr)
        return 2
    if not (math.isfinite(args.max_rate) and args.max_rate >= 0):
        print(f"live: --max-rate must be a finite number >= 0, got {args.max_rate}",
              file=sys.stderr)
        return 2
    return run_node(lambda: LiveNode(args.host, args.port, args.max_rate), "live",
                    config_errors=(ValueError, RuntimeError),
                    on_exit=lambda node, _ex: node.close(), argv=["live", *ros_args])


if __name__ == "__main__":
    sys.exit(main())

"""What the live view shows and accepts, without ROS or a server: channels, conversions, requests.

The ``live`` node (:mod:`drill_tools.live_node`) is a thin adapter around this module.
Each Foxglove channel carries JSON whose field names are those of the ROS message it
mirrors (``/drill/state.bit_speed`` is the same path live and in a recorded bag), so one
layout (``layouts/drill_foxglove_layout.json`` (share/drill_tools)) serves both. Non-finite numbers
become ``null`` (JSON has no NaN). Times are simulated seconds; log times are simulated
nanoseconds, as in the bags.
"""
from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Mapping

#: the 20 s window of the NORCE stick-slip index [s of simulated time]
STICK_SLIP_WINDOW = 20.0
#: the index is published this often [s of simulated time]
STICK_SLIP_PERIOD = 0.1
#: the WOB channel repeats its value at least this often [s of simulated time], for late
#: subscribers
WOB_REPEAT = 1.0

PHASE_NAMES = {0: "stick", 1: "stick_to_slip", 2: "slip"}
FAULT_NAMES = {1: "command_timeout", 2: "command_rejected", 4: "torque_saturated",
               8: "wob_rejected", 16: "command_spoofed", 32: "command_sequence", 64: "overrun"}
RUN_STATE_NAMES = {0: "waiting", 1: "running", 2: "completed", 3: "failed", 4: "stopped"}

STATE_FIELDS = ("sequence", "table_speed", "bit_speed", "bit_torque", "weight_on_bit",
                "commanded_torque", "applied_torque", "friction_phase", "active_controller",
                "faults")
COMMAND_FIELDS = ("state_sequence", "torque", "controller", "sliding_surface", "equivalent_torque",
                  "switching_torque", "input_rejected")


def _number(kind: str, unit: str = "", nullable: bool = False) -> dict:
    d: dict[str, Any] = {"type": [kind, "null"] if nullable else kind}
    if unit:
        d["description"] = f"[{unit}]"
    return d


def _schema(title: str, properties: Mapping[str, dict]) -> dict:
    return {"title": title, "type": "object", "properties": dict(properties)}


#: the channels ``live`` advertises: topic -> JSON schema (the schema's title is its name)
CHANNELS: dict[str, dict] = {
    "/drill/state": _schema("drill.DrillState", {
        "time": _number("number", "s, simulated"),
        "sequence": _number("integer"),
        "table_speed": _number("number", "rad/s", True),
        "bit_speed": _number("number", "rad/s", True),
        "bit_torque": _number("number", "N m", True),
        "weight_on_bit": _number("number", "N", True),
        "commanded_torque": _number("number", "N m", True),
        "applied_torque": _number("number", "N m", True),
        "friction_phase": _number("integer"), "phase_name": {"type": "string"},
        "active_controller": {"type": "string"}, "faults": _number("integer"),
        "fault_names": {"type": "array", "items": {"type": "string"}},
        "target_speed": _number(
            "number", "rad/s; the active controller's target, null if it has none", True)}),
    "/drill/torque_cmd": _schema("drill.TorqueCommand", {
        "time": _number("number", "s, simulated: stamp of the answered state"),
        "state_sequence": _number("integer"), "torque": _number("number", "N m", True),
        "controller": {"type": "string"}, "sliding_surface": _number("number", "rad/s", True),
        "equivalent_torque": _number("number", "N m", True),
        "switching_torque": _number("number", "N m", True),
        "input_rejected": {"type": "boolean"}}),
    "/drill/state_estimate": _schema("drill.StateEstimate", {
        "time": _number("number", "s, simulated: stamp of the estimated state"),
        "sequence": _number("integer"),
        "table_speed": _number("number", "rad/s, as read", True),
        "bit_speed": _number("number", "rad/s", True),
        "bit_torque": _number("number", "N m", True), "faults": _number("integer"),
        "fault_names": {"type": "array", "items": {"type": "string"}}}),
    "/drill/active_controller": _schema("drill.ActiveController", {"data": {"type": "string"}}),
    "/drill/weight_on_bit": _schema("drill.WeightOnBit", {"data": _number("number", "N", True)}),
    "/drill/target_speed": _schema("drill.TargetSpeed", {
        "controller": {"type": "string"}, "data": _number("number", "rad/s", True)}),
    "/drill/stick_slip_index": _schema("drill.StickSlipIndex", {
        "data": _number("number", "-; (max - min) / (2 mean) of the bit speed, null while the bit "
                                  "is stopped", True),
        "window": _number("number", "s, simulated"), "samples": _number("integer"),
        "bit_stopped": {"type": "boolean"}}),
    "/drill/run_status": _schema("drill.RunStatus", {
        "state": _number("integer"), "state_name": {"type": "string"},
        "reason": {"type": "string"},
        "last_sequence": _number("integer"), "expected_states": _number("integer")}),
    "/drill/live/requests": _schema("drill.LiveRequest", {
        "topic": {"type": "string"}, "request": {"type": "string"}, "ok": {"type": "boolean"},
        "outcome": {"type": "string", "enum": ["applied", "refused", "dropped"]},
        "message": {"type": "string"}}),
    "/drill/live/streams": _schema("drill.LiveStream", {
        "stream": {"type": "string"}, "reading": {"type": "boolean"},
        "publishers": _number("integer", "-; the stream's writers this view's reader is matched "
                                         "to")}),
}

#: the control stream each channel is made from (the live view subscribes to a stream while a
#: client watches)
STREAM_CHANNELS = ({"/drill/state": ("/drill/state", "/drill/stick_slip_index",
                                     "/drill/weight_on_bit"),
                                     "/drill/torque_cmd": ("/drill/torque_cmd",),
                                     "/drill/state_estimate": ("/drill/state_estimate",)})

#: requests waiting for the plant beyond the one in flight; one more is dropped, and told so
MAX_PENDING_REQUESTS = 64
#: wall seconds a request may wait for the plant's answer before it is reported as unanswered
REQUEST_TIMEOUT = 5.0
#: wall seconds a request may wait for the plant's service to be discovered (a plant's services
#: are discovered apart from its streams, and later under load) before it is refused: no plant
SERVICE_WAIT = 10.0

#: topics a Foxglove client may publish on (JSON), and what each one asks of the plant
CLIENT_TOPICS = {
    "/drill/wob": 'a WOB step: {"data": N} (std_msgs/Float64 as JSON) or {"weight_on_bit": N, '
                  '"at_time": s}',
    "/drill/switch_controller": 'a controller switch: {"activate_controller": "smc3", '
                                '"strictness": "strict" | "best_effort", "activate_at": s}',
}


class RequestError(ValueError):
    """A client message the live view refuses before it reaches the plant; the text says why."""


@dataclass(frozen=True)
class WobRequest:
    """``/drill/set_weight_on_bit``: weight [N] at simulated time ``at_time`` [s] (<= now: next
    step)."""

    weight_on_bit: float
    at_time: float = 0.0


@dataclass(frozen=True)
class SwitchRequest:
    """``/drill/switch_controller``: activate a controller at ``activate_at`` [s] (<= now: next
    boundary)."""

    activate_controller: str
    strict: bool = True
    activate_at: float = 0.0


def finite_or_none(x: float) -> float | None:
    """``x`` as a float, or None if it is not finite (JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


def names_of(mask: int, names: Mapping[int, str]) -> list[str]:
    """Names of the bits set in ``mask``."""
    return [name for bit, name in sorted(names.items()) if mask & bit]


def state_json(msg: Any, time: float, target_speed: float = math.nan) -> dict:
    """The ``/drill/state`` channel's message of a ``drill_msgs/DrillState`` (at simulated ``time``
    [s])."""
    out = {f: getattr(msg, f) for f in STATE_FIELDS}
    for f in ("table_speed", "bit_speed", "bit_torque", "weight_on_bit", "commanded_torque",
              "applied_torque"):
        out[f] = finite_or_none(out[f])
    out["time"] = time
    out["phase_name"] = PHASE_NAMES.get(msg.friction_phase, "unknown")
    out["fault_names"] = names_of(msg.faults, FAULT_NAMES)
    out["target_speed"] = finite_or_none(target_speed)
    return out


def estimate_json(msg: Any, time: float) -> dict:
    """The ``/drill/state_estimate`` channel's message of the observer's
    ``drill_msgs/DrillState``."""
    return {"time": time, "sequence": msg.sequence, "table_speed": finite_or_none(msg.table_speed),
            "bit_speed": finite_or_none(msg.bit_speed),
            "bit_torque": finite_or_none(msg.bit_torque), "faults": msg.faults,
            "fault_names": names_of(msg.faults, FAULT_NAMES)}


def command_json(msg: Any, time: float) -> dict:
    """The ``/drill/torque_cmd`` channel's message of a ``drill_msgs/TorqueCommand``."""
    out = {f: getattr(msg, f) for f in COMMAND_FIELDS}
    for f in ("torque", "sliding_surface", "equivalent_torque", "switching_torque"):
        out[f] = finite_or_none(out[f])
    out["time"] = time
    return out


def run_status_json(msg: Any) -> dict:
    """The ``/drill/run_status`` channel's message of a ``drill_msgs/RunStatus``."""
    return {"state": msg.state, "state_name": RUN_STATE_NAMES.get(msg.state, "unknown"),
            "reason": msg.reason, "last_sequence": msg.last_sequence,
            "expected_states": msg.expected_states}


class StickSlipWindow:
    """The NORCE stick-slip index over a sliding window of simulated time.

    (max - min) / (2 mean) of the bit speed over the last ``window`` seconds
    (:func:`drill_controller.metrics.stick_slip_index`); 1 or more means the bit stops.
    Non-finite samples are skipped.
    """

    def __init__(self, window: float = STICK_SLIP_WINDOW) -> None:
        if not window > 0:
            raise ValueError(f"window must be > 0 s, got {window!r}")
        self.window = float(window)
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, time: float, bit_speed: float) -> None:
        """Add one sample; a time before the newest (a restarted plant) starts the window anew."""
        if not (math.isfinite(time) and math.isfinite(bit_speed)):
            return
        if self._samples and time < self._samples[-1][0]:
            self._samples.clear()
        self._samples.append((time, bit_speed))
        while self._samples[0][0] < time - self.window:
            self._samples.popleft()

    def __len__(self) -> int:
        return len(self._samples)

    def message(self) -> dict:
        """The ``/drill/stick_slip_index`` channel's message."""
        from drill_controller.metrics import stick_slip_index
        if not self._samples:
            return {"data": None, "window": self.window, "samples": 0, "bit_stopped": False}
        index = stick_slip_index([w for _, w in self._samples])
        return {"data": finite_or_none(index), "window": self.window,
                "samples": len(self._samples), "bit_stopped": not math.isfinite(index)}


class RateLimiter:
    """A token bucket: at most ``max_rate`` events per second on average, bursts of ``max_rate /
    2``.

    A steady stream below the rate passes whole (every state of a 100 Hz plant under 120/s);
    a faster one is sampled evenly. The burst is half a second of the rate: a view that was held
    up (a busy machine) takes the states that queued meanwhile at once, and passes them whole if
    it fell behind by less than that. ``max_rate = 0`` lets everything pass.
    """

    def __init__(self, max_rate: float) -> None:
        if not (math.isfinite(max_rate) and max_rate >= 0):
            raise ValueError(f"max_rate must be a finite number >= 0, got {max_rate!r}")
        self.max_rate = float(max_rate)
        self.burst = max(1.0, self.max_rate / 2)
        self._tokens = self.burst
        self._at: float | None = None

    def allow(self, now: float) -> bool:
        """Whether an event at ``now`` [s, monotonic] passes."""
        if self.max_rate == 0:
            return True
        if self._at is not None:
            self._tokens = min(self.burst, self._tokens + max(0.0, now - self._at) * self.max_rate)
        self._at = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


def _number_field(body: Mapping, key: str, default: float | None = None) -> float:
    value = body.get(key, default)
    if value is None:
        raise RequestError(f"missing {key!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RequestError(f"{key} must be a number, got {value!r}")
    return float(value)


def parse_request(topic: str, data: bytes) -> WobRequest | SwitchRequest:
    """Turn a client's JSON message on ``topic`` into a plant request.

    Only the form is checked here (JSON object, numbers, a name): whether the plant accepts the
    value (range, a running controller) is its service's decision, as for any other caller.

    Raises
    ------
    RequestError
        The topic is not one of :data:`CLIENT_TOPICS` or the message is malformed.
    """
    if topic not in CLIENT_TOPICS:
        raise RequestError(
            f"{topic} is not a topic the live view accepts (accepts: {sorted(CLIENT_TOPICS)})")
    try:
        body = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise RequestError(f"not JSON: {exc}") from None
    if not isinstance(body, dict):
        raise RequestError(f"expected a JSON object, got {type(body).__name__}")
    if topic == "/drill/wob":
        key = "weight_on_bit" if "weight_on_bit" in body else "data"
        # the number is passed on as given (NaN, negative, too large): the plant's service refuses
        # it
        return WobRequest(_number_field(body, key), _number_field(body, "at_time", 0.0))
    name = body.get("activate_controller")
    if not isinstance(name, str) or not name:
        raise RequestError(f"activate_controller must be a controller name, got {name!r}")
    strictness = body.get("strictness", "strict")
    if strictness not in ("strict", "best_effort"):
        raise RequestError(f"strictness must be 'strict' or 'best_effort', got {strictness!r}")
    return SwitchRequest(name, strictness == "strict", _number_field(body, "activate_at", 0.0))


def layout_topics(layout: Mapping) -> set[str]:
    """Topics a Foxglove layout reads: every ``/topic.field`` path and ``topicPath`` of its
    panels."""
    found: set[str] = set()

    def topic_of(path: str) -> str:
        return path.split(".", 1)[0].split("{", 1)[0]

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("value", "topicPath",
                           "path") and isinstance(value, str) and value.startswith("/"):
                    found.add(topic_of(value))
                else:
                    walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)
    walk(layout.get("configById", {}))
    return found


import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from drill_tools import live_view as view

LAYOUT = Path(__file__).resolve().parents[1] / "layouts" / "drill_foxglove_layout.json"


def _state(**kw):
    base = dict(sequence=7, table_speed=3.0, bit_speed=math.nan, bit_torque=1.0, weight_on_bit=3e4,
                commanded_torque=2.0, applied_torque=2.0, friction_phase=2,
                active_controller="smc3", faults=5)
    base.update(kw)
    return SimpleNamespace(**base)


def test_state_json_keeps_the_message_field_names_and_nulls_non_finite_numbers():
    out = view.state_json(_state(), 0.07, target_speed=3.0)
    assert set(view.STATE_FIELDS) <= set(out)
    assert out["bit_speed"] is None and out["table_speed"] == 3.0 and out["target_speed"] == 3.0
    assert out["phase_name"] == "slip" and out["fault_names"] == ["command_timeout",
                                                                  "torque_saturated"]
    json.dumps(out, allow_nan=False)  # valid JSON: no NaN literal
    assert view.state_json(_state(), 0.0)["target_speed"] is None


def test_command_json():
    msg = SimpleNamespace(state_sequence=3, torque=math.inf, controller="smc1",
                          sliding_surface=-0.5, equivalent_torque=1.0, switching_torque=2.0,
                          input_rejected=True)
    out = view.command_json(msg, 0.03)
    assert (out["torque"] is None and out["sliding_surface"] == -0.5
            and out["input_rejected"] is True)


@pytest.mark.parametrize("mean,amplitude", [(3.0, 1.0), (5.0, 4.0), (2.0, 0.0)])
def test_stick_slip_index_of_a_sine_is_amplitude_over_mean(mean, amplitude):
    w = view.StickSlipWindow(20.0)
    for t in np.arange(0.0, 40.0, 0.01):
        w.add(t, mean + amplitude * math.sin(2 * math.pi * 0.5 * t))
    m = w.message()
    assert m["data"] == pytest.approx(amplitude / mean, rel=1e-3, abs=1e-12)
    assert m["samples"] == pytest.approx(2001, abs=1) and not m["bit_stopped"]


def test_stick_slip_window_forgets_old_samples_and_restarts():
    w = view.StickSlipWindow(1.0)
    w.add(0.0, 100.0)
    for t in np.arange(2.0, 3.0, 0.1):
        w.add(t, 2.0)
    w.add(3.0, math.nan)  # skipped
    assert w.message()["data"] == 0.0
    w.add(0.5, 1.0)  # a restarted plant: time went back
    assert len(w) == 1
    stopped = view.StickSlipWindow()
    stopped.add(0.0, 0.0)
    assert stopped.message() == {"data": None, "window": 20.0, "samples": 1, "bit_stopped": True}
    with pytest.raises(ValueError):
        view.StickSlipWindow(0.0)


@pytest.mark.parametrize("topic,data,expected", [
    ("/drill/wob", b'{"data": 40000}', view.WobRequest(40000.0, 0.0)),
    ("/drill/wob", b'{"weight_on_bit": 1.5e4, "at_time": 12}', view.WobRequest(15000.0, 12.0)),
    # the plant refuses it, not the view
    ("/drill/wob", b'{"data": -5}', view.WobRequest(-5.0, 0.0)),
    ("/drill/switch_controller", b'{"activate_controller": "smc3"}',
     view.SwitchRequest("smc3", True, 0.0)),
    ("/drill/switch_controller", b'{"activate_controller": "pi", "strictness": "best_effort", '
                                 b'"activate_at": 5}', view.SwitchRequest("pi", False, 5.0)),
])
def test_parse_request(topic, data, expected):
    assert view.parse_request(topic, data) == expected


@pytest.mark.parametrize("topic,data,match", [
    ("/drill/other", b"{}", "not a topic"),
    ("/drill/wob", b"{nope", "not JSON"),
    ("/drill/wob", b"\xff\xfe", "not JSON"),
    ("/drill/wob", b"[1, 2]", "JSON object"),
    ("/drill/wob", b"{}", "missing 'data'"),
    ("/drill/wob", b'{"data": "heavy"}', "must be a number"),
    ("/drill/wob", b'{"data": true}', "must be a number"),
    ("/drill/wob", b'{"data": 1, "at_time": "later"}', "at_time must be a number"),
    ("/drill/switch_controller", b'{"activate_controller": 3}', "controller name"),
    ("/drill/switch_controller", b'{"activate_controller": "a", "strictness": "maybe"}',
     "strictness"),
])
def test_parse_request_refuses_malformed_messages(topic, data, match):
    with pytest.raises(view.RequestError, match=match):
        view.parse_request(topic, data)


def test_the_layout_reads_only_advertised_channels_and_publishes_only_accepted_topics():
    layout = json.loads(LAYOUT.read_text())
    read = view.layout_topics(layout)
    assert read <= set(view.CHANNELS), read - set(view.CHANNELS)
    # every plot of the layout is there: speeds, torque with its parts, surface, WOB, state,
    # controller
    assert {"/drill/state", "/drill/torque_cmd", "/drill/active_controller",
            "/drill/stick_slip_index"} <= read
    published = {c["topicName"] for k, c in layout["configById"].items()
                 if k.startswith("Publish!")}
    assert published == set(view.CLIENT_TOPICS)

    def panels(node):
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])
    assert sorted(panels(layout["layout"])) == sorted(layout["configById"])


def test_layout_paths_name_fields_of_the_channel_schemas():
    layout = json.loads(LAYOUT.read_text())
    for cfg in layout["configById"].values():
        for p in cfg.get("paths", []):
            topic, field = p["value"].split(".", 1)
            assert field in view.CHANNELS[topic]["properties"], p["value"]


def test_channel_schemas_are_json_schemas_with_a_title():
    for topic, schema in view.CHANNELS.items():
        assert (schema["type"] == "object" and schema["title"].startswith("drill.")
                and schema["properties"])
        json.dumps(schema)


@pytest.mark.parametrize("rate,max_rate,expected", [(100.0, 250.0, 100.0), (2000.0, 250.0, 250.0),
                                                    (2000.0, 0.0, 2000.0)])
def test_rate_limiter_passes_a_slow_stream_whole_and_samples_a_fast_one(rate, max_rate, expected):
    lim = view.RateLimiter(max_rate)
    seconds = 10.0
    passed = sum(lim.allow(k / rate) for k in range(int(rate * seconds)))
    # a fast stream also gets the first burst (half a second of the rate)
    burst = max_rate / 2 if rate > max_rate > 0 else 0.0
    assert passed == pytest.approx(expected * seconds + burst, rel=0.01)


@pytest.mark.parametrize("stall", [0.1, 0.3, 0.45])
def test_rate_limiter_passes_whole_what_queued_while_the_view_was_held_up(stall):
    # a 100 Hz stream under 120/s; the view stalls, then takes the queued states at once
    lim = view.RateLimiter(120.0)
    assert all(lim.allow(k / 100) for k in range(100))
    t = 1.0 + stall
    queued = int(round(stall * 100))
    assert all(lim.allow(t) for _ in range(queued)), "the backlog of a short stall passes whole"
    assert not all(lim.allow(t) for _ in range(100)), "but a burst is bounded"


def test_rate_limiter_refuses_a_bad_rate():
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            view.RateLimiter(bad)

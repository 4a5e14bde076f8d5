"""``live``: the graph seen from a Foxglove WebSocket client (foxglove.sdk.v1), headless."""
import json
import math
import signal
import time
from collections import Counter

import psutil
import pytest

from drill_tools.foxglove_client import SUBPROTOCOL, FoxgloveClient, wait_for_live_url
from drill_tools.live_view import CHANNELS, STATE_FIELDS, layout_topics
from drill_msgs.msg import DrillState
from graph import QOS, Graph, Listener

pytestmark = pytest.mark.ros


def _layout() -> dict:
    from pathlib import Path

    from ament_index_python.packages import get_package_share_directory
    return json.loads((Path(get_package_share_directory("drill_tools")) / "layouts"
                       / "drill_foxglove_layout.json").read_text())


@pytest.fixture
def rig(tmp_path):
    """Plant (realtime, 100 Hz) under smc3, smc1 standing by, live on a free port; a ROS listener;
    a client."""
    listener = Listener({"/drill/state": (DrillState, QOS)})
    with Graph(tmp_path) as g:
        g.start("smc3", "drill_controller", "smc3")
        g.start("smc1", "drill_controller", "smc1")
        live = g.start("live", "drill_tools", "live", "--port", "0")
        g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_controller:=smc3")
        url = wait_for_live_url(lambda: g.log("live"), live)
        client = FoxgloveClient(url)
        try:
            client.wait_for(lambda: client.server_info is not None
                            and {ch["topic"] for ch in client.channels.values()} >= set(CHANNELS),
                            20, "serverInfo and the advertised channels")
            yield g, live, client, listener
        finally:
            client.close()
            listener.close()


def test_client_sees_the_states_the_plant_published(rig):
    g, live, client, listener = rig
    assert client.ws.subprotocol == SUBPROTOCOL
    assert {"clientPublish", "time"} <= set(client.server_info["capabilities"])
    topics = client.topics()
    assert layout_topics(_layout()) <= set(topics), (
        "the layout names a channel live does not advertise")
    for topic, schema in CHANNELS.items():
        assert (topics[topic]["encoding"] == "json"
                and json.loads(topics[topic]["schema"]) == schema)
    client.subscribe(["/drill/state", "/drill/torque_cmd", "/drill/stick_slip_index",
                      "/drill/live/streams"])
    listener.wait_for(lambda: len(listener.get("/drill/state")) > 20, 30, "states at the listener")
    client.wait_for(lambda: len(client.messages["/drill/state"]) > 20, 30, "states at the client")
    # what a script starting a run after the view waits for (the plant does not wait for a
    # viewer): the view's status of the streams it reads, and the same in its log
    client.wait_for(lambda: client.stream_publishers("/drill/state") == 1
                    and client.stream_publishers("/drill/torque_cmd") == 2, 10,
                    "the view matched to the plant and both controllers")
    assert client.stream_publishers("/drill/state_estimate") == 0
    assert ("/drill/state: 1 publisher(s) matched" in g.log("live")
            and "/drill/torque_cmd: 2 publisher(s) matched" in g.log("live"))
    start = listener.get("/drill/state")[-1].sequence
    listener.wait_for(lambda: listener.get("/drill/state")[-1].sequence >= start + 200, 30,
                      "2 s of states")
    client.wait_for(lambda: client.messages["/drill/state"][-1][1]["sequence"] >= start + 200, 10,
                    "the client to catch up")
    published = {m.sequence: m for m in listener.get("/drill/state")
                 if start < m.sequence <= start + 200}
    received = {m["sequence"]: (t, m) for t, m in client.received("/drill/state")}
    got = [s for s in published if s in received]
    assert len(got) >= 0.9 * len(published), (
        f"{len(got)} of {len(published)} states reached the client")
    for s in got:
        log_time, m = received[s]
        ros = published[s]
        assert log_time == ros.header.stamp.sec * 10**9 + ros.header.stamp.nanosec, (
            "log time = simulated time")
        for f in STATE_FIELDS:
            assert m[f] == getattr(ros, f), f
    cmds = client.received("/drill/torque_cmd")
    assert cmds and cmds[-1][1]["controller"] == "smc3" and math.isfinite(
        cmds[-1][1]["sliding_surface"])
    assert client.times and client.times[-1] > 0
    # the index of a string in stick-slip under SMC-III's start-up: a number or 'bit stopped'
    ssi = client.received("/drill/stick_slip_index")[-1][1]
    assert ssi["samples"] > 0 and (ssi["data"] is not None or ssi["bit_stopped"])


def test_client_publishes_go_through_the_plants_validation(rig):
    g, live, client, listener = rig
    client.subscribe(["/drill/state", "/drill/live/requests", "/drill/active_controller"])
    client.wait_for(lambda: client.messages["/drill/state"], 30, "states")
    wob = client.advertise("/drill/wob", "std_msgs/msg/Float64")
    switch = client.advertise("/drill/switch_controller")

    def answers():
        return [m for _, m in client.received("/drill/live/requests")]

    # the advertisement reaches the server before the data (one connection, in order)
    client.publish(wob, {"data": 42000.0})
    client.wait_for(lambda: len(answers()) >= 1, 20, "the answer to a WOB step")
    assert answers()[0]["ok"], answers()
    sent_at = client.messages["/drill/state"][-1][1]["sequence"]
    client.wait_for(lambda: client.messages["/drill/state"][-1][1]["weight_on_bit"] == 42000.0, 10,
                    "the WOB step in the states")
    first = next(m["sequence"] for _, m in client.received("/drill/state")
                 if m["weight_on_bit"] == 42000.0)
    assert first <= sent_at + 3, "the step takes effect at the next integration step"
    for bad in ({"data": -1.0}, {"data": "heavy"}, b"{not json", {"weight_on_bit": 1e12}):
        client.publish(wob, bad)
    client.publish(switch, {"activate_controller": "no_such_controller"})
    client.wait_for(lambda: len(answers()) >= 6, 20, "the refusals")
    assert [a["ok"] for a in answers()[1:6]] == [False] * 5, answers()
    errors = [s for s in client.statuses if s["level"] == 2]
    assert len(errors) >= 5 and all("refused" in s["message"] for s in errors)
    # the run goes on, with the accepted WOB
    seq = client.messages["/drill/state"][-1][1]["sequence"]
    client.wait_for(lambda: client.messages["/drill/state"][-1][1]["sequence"] > seq + 20, 10,
                    "more states")
    assert client.messages["/drill/state"][-1][1]["weight_on_bit"] == 42000.0
    assert g.procs["plant"].poll() is None and live.poll() is None
    client.publish(switch, {"activate_controller": "smc1", "strictness": "strict"})
    client.wait_for(lambda: len(answers()) >= 7, 20, "the answer to a switch")
    assert answers()[6]["ok"], answers()[6]
    client.wait_for(lambda: client.messages["/drill/state"][-1][1]["active_controller"] == "smc1",
                    10, "smc1 driving the plant")
    client.wait_for(lambda: client.received("/drill/active_controller")[-1][1]["data"] == "smc1",
                    10, "the active-controller channel")


def test_live_binds_loopback_by_default_and_stops_on_sigint(rig):
    g, live, client, listener = rig
    sockets = [c for c in psutil.Process(live.pid).net_connections(kind="inet")
               if c.status == psutil.CONN_LISTEN]
    assert sockets and all(c.laddr.ip == "127.0.0.1" for c in sockets), sockets
    client.subscribe(["/drill/state"])
    client.wait_for(lambda: client.messages["/drill/state"], 30, "states")
    t0 = time.monotonic()
    live.send_signal(signal.SIGINT)
    assert live.wait(10) == 0
    assert time.monotonic() - t0 < 10
    client.wait_for(lambda: not client._thread.is_alive(), 10,
                    "the server to close the connection")
    assert "Traceback" not in g.log("live")
    assert g.procs["plant"].poll() is None, "the plant runs on without the live view"


def test_every_request_of_a_burst_gets_one_answer(rig):
    g, live, client, listener = rig
    client.subscribe(["/drill/state", "/drill/live/requests"])
    client.wait_for(lambda: client.messages["/drill/state"], 30, "states")
    wob = client.advertise("/drill/wob", "std_msgs/msg/Float64")
    sent = [40000.0 + k for k in range(150)]
    for value in sent:
        client.publish(wob, {"data": value})
    client.wait_for(lambda: len(client.received("/drill/live/requests")) >= len(sent), 60,
                    "an answer per request")
    answers = [m for _, m in client.received("/drill/live/requests")]
    assert len(answers) == len(sent)
    outcomes = Counter(a["outcome"] for a in answers)
    assert set(outcomes) <= {"applied", "dropped"} and outcomes["applied"] >= 1, outcomes
    assert all(a["ok"] == (a["outcome"] == "applied") for a in answers)
    # answered in the order sent; the plant runs with the last applied step
    values = [json.loads(a["request"])["data"] for a in answers]
    assert sorted(values) == sent
    last = [v for v, a in zip(values, answers) if a["outcome"] == "applied"][-1]
    client.wait_for(lambda: client.messages["/drill/state"][-1][1]["weight_on_bit"] == last, 10,
                    "the last applied WOB in the states")
    logged = g.log("live")
    assert (logged.count(": dropped: ") == outcomes["dropped"]
            and logged.count(": accepted: ") >= outcomes["applied"])


def test_a_request_waits_for_the_plants_service_and_without_a_plant_is_refused(tmp_path):
    """A plant's services are discovered apart from its streams (later under load): a request
    waits for them up to SERVICE_WAIT; a request no plant could take is refused after it."""
    from drill_tools.live_view import SERVICE_WAIT
    with Graph(tmp_path) as g:
        live = g.start("live", "drill_tools", "live", "--port", "0")
        client = FoxgloveClient(wait_for_live_url(lambda: g.log("live"), live))
        try:
            # the server advertises its channels after its serverInfo
            client.wait_for(lambda: client.server_info is not None
                            and "/drill/live/requests" in client.topics(), 20,
                            "serverInfo and the requests channel")
            client.subscribe(["/drill/live/requests"])
            wob = client.advertise("/drill/wob", "std_msgs/msg/Float64")

            def answers():
                return [m for _, m in client.received("/drill/live/requests")]

            sent = time.monotonic()
            client.publish(wob, {"data": 41000.0})
            client.wait_for(lambda: answers(), 3 * SERVICE_WAIT, "the answer with no plant")
            waited = time.monotonic() - sent
            assert answers()[0]["outcome"] == "refused" and "no plant" in answers()[0]["message"]
            assert waited >= SERVICE_WAIT - 0.5, f"refused after {waited:.1f} s, not waited"
            # a request sent while the plant starts (its service not discovered yet) is answered
            g.start("smc3", "drill_controller", "smc3")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                    "initial_controller:=smc3")
            client.publish(wob, {"data": 42000.0})
            client.wait_for(lambda: len(answers()) >= 2, 3 * SERVICE_WAIT,
                            "the answer once a plant runs")
            assert answers()[1]["outcome"] == "applied", answers()[1]
        finally:
            client.close()


def test_live_on_a_port_in_use_says_so_in_one_line(tmp_path):
    import socket
    with socket.socket() as s, Graph(tmp_path) as g:
        s.bind(("127.0.0.1", 0))
        s.listen()
        p = g.start("live", "drill_tools", "live", "--port", str(s.getsockname()[1]))
        assert p.wait(30) == 2
        log = g.log("live")
    assert "cannot serve on 127.0.0.1:" in log and "Address already in use" in log
    assert "Traceback" not in log


@pytest.mark.parametrize("args,match", [(["--port", "70000"], "--port must be in [0, 65535]"),
                                        (["--max-rate", "nan"],
                                         "--max-rate must be a finite number")])
def test_live_refuses_bad_arguments(tmp_path, args, match):
    with Graph(tmp_path) as g:
        p = g.start("live", "drill_tools", "live", *args)
        assert p.wait(30) == 2
        assert match in g.log("live")

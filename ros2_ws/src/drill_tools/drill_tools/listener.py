"""An in-process node that collects messages of given topics on a background thread.

Used by the tests and the reliability study to see the graph as a user would
(``ros2 topic echo``), and to call services and set parameters of other nodes.
"""
from __future__ import annotations

import threading
import time
from collections import defaultdict

import rclpy
from rclpy.executors import SingleThreadedExecutor

from drill_plant.qos import WATCH_QOS
from drill_plant.timebase import from_stamp


class Listener:
    """An in-process node that records messages of given topics on a background thread.

    ``topics`` maps a topic to ``(message type, QoS)``; :meth:`get` returns what arrived,
    :meth:`write_times` when each was written (the DDS source timestamps, the writer's clock) [s]
    and :meth:`receive_times` when this listener's callback ran (``time.perf_counter``) [s].
    """

    def __init__(self, topics: dict, name: str = "test_listener",
                 use_sim_time: bool = False) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx,
                                      parameter_overrides=[rclpy.parameter.Parameter(
                                          "use_sim_time", rclpy.Parameter.Type.BOOL,
                                          use_sim_time)])
        self.msgs = defaultdict(list)
        self.written = defaultdict(list)
        self.received = defaultdict(list)
        self.lock = threading.Lock()
        for topic, (typ, qos) in topics.items():
            self.node.create_subscription(typ, topic, self._cb(topic), qos)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _cb(self, topic):
        def cb(m, info):
            now = time.perf_counter()
            with self.lock:
                self.msgs[topic].append(m)
                self.written[topic].append(info["source_timestamp"] * 1e-9)
                self.received[topic].append(now)
        return cb

    def receive_times(self, topic) -> list[float]:
        """When each message of :meth:`get` reached this listener (``time.perf_counter``) [s]."""
        with self.lock:
            return list(self.received[topic])

    def write_times(self, topic) -> list[float]:
        """Source timestamps of what :meth:`get` returns for ``topic`` (system clock) [s]."""
        with self.lock:
            return list(self.written[topic])

    def _spin(self):
        while not self._stop:
            self.ex.spin_once(timeout_sec=0.05)

    def wait_matched(self, topic: str, timeout: float = 30.0, publishers: int = 1) -> None:
        """Wait until the subscription of ``topic`` is matched to ``publishers`` publishers (the
        live streams are volatile: what a publisher sends before the match never reaches this
        listener)."""
        sub = next(s for s in self.node.subscriptions if s.topic_name == topic)
        self.wait_for(lambda: sub.get_publisher_count() >= publishers, timeout,
                      f"{publishers} publisher(s) of {topic} matched")

    def wait_node(self, node_name: str, timeout: float = 30.0, subscribes: str | None = None,
                  publishes: str | None = None) -> None:
        """Wait until the node ``node_name`` is in the graph with a subscription to
        ``subscribes`` and a publisher of ``publishes``: a node is there for a run once its
        endpoints are (the graph says so; its log does not need to be read)."""
        def present() -> bool:
            node = self.node
            return (node_name in node.get_node_names()
                    and (subscribes is None
                         or any(e.node_name == node_name
                                for e in node.get_subscriptions_info_by_topic(subscribes)))
                    and (publishes is None
                         or any(e.node_name == node_name
                                for e in node.get_publishers_info_by_topic(publishes))))
        what = f"node {node_name!r} in the graph" + (f", subscribed to {subscribes}" if subscribes
                                                     else "") + (
            f", publishing {publishes}" if publishes else "")
        self.wait_for(present, timeout, what)

    def get(self, topic):
        """What arrived on ``topic`` so far, in arrival order."""
        with self.lock:
            return list(self.msgs[topic])

    def wait_for(self, predicate, timeout: float, what: str = "condition"):
        """Wait until ``predicate()`` is true (checked every 20 ms), else AssertionError naming
        ``what``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        """Call the service ``name`` and wait for its answer (TimeoutError if none within
        ``timeout``)."""
        client = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {name} not available after {timeout:g} s")
        fut = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not fut.done():
            raise TimeoutError(f"service {name} did not answer within {timeout:g} s")
        return fut.result()

    def start_plant(self, timeout: float = 10.0) -> bool:
        """Call a waiting plant's ``/drill/start`` (``wait_for_start``); whether it started.

        With one core busy no answer came once within 10 s. Where the request reached the plant and
        only its answer was lost, calling again would be a second start (refused by design), so a
        missing answer is judged by the plant's latched ``/drill/run_status``: started once it has
        left ``STATE_WAITING``.
        """
        from std_srvs.srv import Trigger
        from drill_msgs.msg import RunStatus
        from drill_plant.qos import LATCHED_QOS
        if not any(s.topic_name == "/drill/run_status" for s in self.node.subscriptions):
            self.node.create_subscription(RunStatus, "/drill/run_status",
                                          self._cb("/drill/run_status"), LATCHED_QOS)
        try:
            return self.call(Trigger, "/drill/start", Trigger.Request(), timeout).success
        except TimeoutError:
            self.wait_for(lambda: any(m.state != RunStatus.STATE_WAITING
                                      for m in self.get("/drill/run_status")),
                          timeout,
                          "the plant's run status after a /drill/start whose answer was lost")
            return True

    def publisher(self, typ, topic, qos=WATCH_QOS):
        """A publisher of this listener's node (WATCH_QOS unless given)."""
        return self.node.create_publisher(typ, topic, qos)

    def close(self):
        """Stop and destroy the node (once; a second call does nothing)."""
        if self._stop:
            return
        self._stop = True
        self.thread.join(2)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def set_parameters(self, node_name: str, params: list, timeout: float = 10.0):
        """``ros2 param set``: the results (successful, reason) for ``params`` on ``node_name``."""
        from rcl_interfaces.srv import SetParameters
        req = SetParameters.Request(parameters=[p.to_parameter_msg() for p in params])
        return self.call(SetParameters, f"/{node_name}/set_parameters", req, timeout).results


def stamp(msg) -> float:
    """Header stamp of a message [s]."""
    return from_stamp(msg.header.stamp)

"""Helpers for the integration tests: real node processes, stopped by PID; an in-process listener."""
from __future__ import annotations

import subprocess
import threading
import time
from collections import defaultdict
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from drill_bringup import processes

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Graph:
    """Processes of one test; ``with Graph(tmp_path) as g: g.start(...)``; all stopped at exit."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = Path(log_dir)
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = []

    def start(self, tag: str, pkg: str, exe: str, *args: str) -> subprocess.Popen:
        log = open(self.log_dir / f"{tag}.log", "w")
        self._logs.append(log)
        p = processes.start(pkg, exe, list(args), log=log)
        self.procs[tag] = p
        return p

    def log(self, tag: str) -> str:
        return (self.log_dir / f"{tag}.log").read_text()

    def __enter__(self) -> "Graph":
        return self

    def __exit__(self, *exc) -> None:
        processes.stop_all(list(self.procs.values()))
        for log in self._logs:
            log.close()


class Listener:
    """An in-process node that records messages of given topics on a background thread."""

    def __init__(self, topics: dict, name: str = "test_listener", use_sim_time: bool = False) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx,
                                      parameter_overrides=[rclpy.parameter.Parameter(
                                          "use_sim_time", rclpy.Parameter.Type.BOOL, use_sim_time)])
        self.msgs = defaultdict(list)
        self.lock = threading.Lock()
        for topic, (typ, qos) in topics.items():
            self.node.create_subscription(typ, topic, self._cb(topic), qos)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _cb(self, topic):
        def cb(m):
            with self.lock:
                self.msgs[topic].append(m)
        return cb

    def _spin(self):
        while not self._stop:
            self.ex.spin_once(timeout_sec=0.05)

    def get(self, topic):
        with self.lock:
            return list(self.msgs[topic])

    def wait_for(self, predicate, timeout: float, what: str = "condition"):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available"
        fut = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert fut.done(), f"service {name} did not answer"
        return fut.result()

    def publisher(self, typ, topic, qos=QOS):
        return self.node.create_publisher(typ, topic, qos)

    def close(self):
        self._stop = True
        self.thread.join(2)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

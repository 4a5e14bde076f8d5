"""Controller nodes: ``ros2 run drill_controller smc1 | smc2 | smc3 | baseline | constant | ...``.

Each node wraps one control law. It subscribes to ``/drill/state`` and, while
the plant names it as the active controller, answers every state with a
``/drill/torque_cmd``. When it becomes active it resets its law from that
measurement (bumpless: its integrals start at switch-on). Gains are ROS
parameters named as in ``paper_gains.yaml`` (nested ones with a dot:
``estimates.table_inertia``); ``gains_file`` loads a YAML file of them.
"""
from __future__ import annotations

import math
import sys

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from drill_msgs.msg import DrillState, TorqueCommand
from drill_plant.node_main import run_node

from .base import Command, ConfigError, Measurement
from .registry import LAWS, law_parameters, load_gains, make_law

CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)


def _flatten(params: dict) -> dict:
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in v.items()})
        else:
            out[k] = v
    return out


def _nest(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        if "." in k:
            a, b = k.split(".", 1)
            out.setdefault(a, {})[b] = v
        else:
            out[k] = v
    return out


class ControllerNode(Node):
    """Thin ROS adapter around one :class:`drill_controller.base.ControlLaw`."""

    def __init__(self, law: str, node_name: str | None = None) -> None:
        super().__init__(node_name or law)
        self.declare_parameter("controller_name", self.get_name(),
                               ParameterDescriptor(description="name the plant activates this controller by"))
        self.declare_parameter("control_period", 0.0, ParameterDescriptor(
            description="compute a new torque at most this often [s] (0: at every state); held in between"))
        self.declare_parameter("gains_file", "", ParameterDescriptor(
            description="YAML file: law name -> parameters (overridden by individual parameters)"))
        defaults = _flatten(law_parameters(law))
        gains_file = self.get_parameter("gains_file").value
        if gains_file:
            defaults.update(_flatten(load_gains(gains_file).get(law, {})))
        for key, value in defaults.items():
            value = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value
            self.declare_parameter(key, value, ParameterDescriptor(description=f"{law} parameter {key}"))
        values = {k: self.get_parameter(k).value for k in defaults}
        self.name_ = self.get_parameter("controller_name").value
        self.law = make_law(law, _nest(values), name=self.name_)
        self.period = float(self.get_parameter("control_period").value)
        if not (math.isfinite(self.period) and self.period >= 0):
            raise ConfigError(f"control_period must be >= 0, got {self.period!r}")
        self.active = False
        self._last_compute = -math.inf
        self._held: Command | None = None
        self.pub = self.create_publisher(TorqueCommand, "/drill/torque_cmd", CONTROL_QOS)
        self.create_subscription(DrillState, "/drill/state", self.on_state, CONTROL_QOS)
        self.get_logger().info(f"{law} controller {self.name_!r} ready")

    def on_state(self, msg: DrillState) -> None:
        if msg.active_controller != self.name_:
            if self.active:
                self.get_logger().info(f"deactivated at t = {msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9:.3f} s")
            self.active = False
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        m = Measurement(t, np.asarray(msg.angles), np.asarray(msg.velocities), msg.applied_torque)
        if not self.active:
            self.active = True
            self.law.reset(m)
            self._last_compute = -math.inf
            self.get_logger().info(f"activated at t = {t:.3f} s (state {msg.sequence})")
        if self._held is None or t - self._last_compute >= self.period - 1e-9:
            cmd = self.law.update(m)
            self._held, self._last_compute = cmd, t
            if cmd.input_rejected:
                self.get_logger().warning("non-finite measurement: holding the last torque",
                                          throttle_duration_sec=1.0)
        cmd = self._held
        out = TorqueCommand()
        out.header = msg.header
        out.state_sequence = msg.sequence
        out.torque = cmd.torque
        out.controller = self.name_
        out.sliding_surface, out.equivalent_torque, out.switching_torque = (
            cmd.sliding_surface, cmd.equivalent, cmd.switching)
        out.input_rejected = cmd.input_rejected
        self.pub.publish(out)


def main(law: str | None = None, argv: list[str] | None = None) -> int:
    if law not in LAWS:
        print(f"controller: unknown control law {law!r}; known: {sorted(LAWS)}", file=sys.stderr)
        return 2
    return run_node(lambda: ControllerNode(law), law, (ConfigError, ValueError), argv=argv)


def _entry(law: str):
    def run() -> int:
        return main(law)
    run.__name__ = f"main_{law}"
    return run


for _law in LAWS:
    globals()[f"main_{_law}"] = _entry(_law)

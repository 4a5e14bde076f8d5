"""A table-speed PI controller node written from docs/controller_contract.md alone."""
import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from drill_msgs.msg import DrillState, TorqueCommand


class TablePI(Node):
    """A PI on the table speed (3 rad/s), following docs/controller_contract.md."""

    def __init__(self):
        super().__init__("my_pi")
        self.qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.sub = self.create_subscription(DrillState, "/drill/state", self.on_state, self.qos)
        self.pub = None                                # offered once this side hears a plant
        self.join = self.create_timer(0.05, self.offer)
        self.active, self.integral, self.torque, self.last = False, 0.0, 0.0, None

    def offer(self, heard=False):
        if self.pub is None and (heard or self.sub.get_publisher_count() >= 1):
            self.pub = self.create_publisher(TorqueCommand, "/drill/torque_cmd", self.qos)
            self.join.cancel()

    def forget(self):
        self.active = False                            # the next state of ours activates afresh

    def on_state(self, s):
        self.offer(heard=True)                         # a state heard is a match
        t = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
        if self.last is not None and t < self.last:
            self.forget()                              # a new run: nothing carried over
        self.last = t
        if s.active_controller != self.get_name():
            self.active = False                        # not ours: no answer
            return
        # activation: bumpless from the torque acting
        if not self.active:
            self.active, self.integral, self.torque, self.since = (True, s.applied_torque,
                                                                   s.applied_torque, t)
        dt, self.since = t - self.since, t
        rejected = not all(math.isfinite(v) for v in (s.table_speed, *s.velocities))
        if not rejected:
            e = 3.0 - s.table_speed
            self.integral += 2000.0 * e * dt
            self.torque = 5000.0 * e + self.integral
        self.pub.publish(TorqueCommand(header=s.header, state_sequence=s.sequence,
                                       torque=self.torque, controller=self.get_name(),
                                       input_rejected=rejected))


def main():
    rclpy.init()
    try:
        rclpy.spin(TablePI())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass                                           # Ctrl-C, SIGTERM: a clean exit
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

"""Publishes one known DrillState on /drill/state every 50 ms (for test_workspace)."""
import rclpy
from rclpy.executors import ExternalShutdownException

from drill_msgs.msg import DrillState


def known_state() -> DrillState:
    m = DrillState()
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 345000000
    m.header.frame_id = "drill_string"
    m.sequence = 7
    m.angles = [0.5, 0.25, 0.125, -1.0]
    m.velocities = [3.0, 2.5, -0.5, 1e-300]
    m.table_speed, m.bit_speed, m.bit_torque = 3.0, 1e-300, -3600.0
    m.weight_on_bit, m.commanded_torque, m.applied_torque = 30000.0, 5000.5, 4999.25
    m.friction_phase = DrillState.PHASE_STICK_TO_SLIP
    m.active_controller = "smc3"
    m.faults = DrillState.FAULT_COMMAND_TIMEOUT | DrillState.FAULT_TORQUE_SATURATED
    return m


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("helper_pub_state")
    pub = node.create_publisher(DrillState, "/drill/state", 10)
    node.create_timer(0.05, lambda: pub.publish(known_state()))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

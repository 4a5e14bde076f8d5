"""What the plant asks of the ROS graph: who runs a controller, another plant, another clock.

Graph queries only (rclpy's graph cache, no messages): the plant node calls these at start-up,
for a strict switch, and once a second while it runs.
"""
from __future__ import annotations

from rclpy.node import Node

from .command_guard import UNKNOWN_NODE_NAME


def controller_running(node: Node, name: str) -> bool:
    """A node of this name has a ``/drill/torque_cmd`` publisher and a ``/drill/state`` subscription."""
    return (any(e.node_name == name for e in node.get_publishers_info_by_topic("/drill/torque_cmd"))
            and any(e.node_name == name for e in node.get_subscriptions_info_by_topic("/drill/state")))


def other_plants(node: Node) -> int:
    """Plants in the domain besides this one (by node name, or by ``/drill/state`` writers)."""
    return max(node.get_node_names().count("drill_plant") - 1, node.count_publishers("/drill/state") - 1, 0)


def other_clock_writers(node: Node) -> list[str]:
    """Names of the nodes other than ``node`` that publish ``/clock`` (sorted)."""
    return sorted({e.node_name if e.node_name and e.node_name != UNKNOWN_NODE_NAME
                   else "<a node not yet named in discovery>"
                   for e in node.get_publishers_info_by_topic("/clock") if e.node_name != node.get_name()})

"""One node per role name in a ROS domain: the plant, each controller.

DDS lets any number of nodes share a name. Each node of a role announces
itself, latched, on ``/drill/announce`` (std_msgs/String, JSON ``{"name",
"created_ns"}``); a node that hears an announcement of its own name from
another publisher created earlier is the duplicate and steps aside. Latched
announcements reach a newcomer as soon as it matches, whenever that is, so
no fixed discovery window decides it.
"""
from __future__ import annotations

import json
import time
import uuid
from typing import Callable

from rclpy.node import Node
from std_msgs.msg import String

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .qos import LATCHED_QOS, quiet_publisher, quiet_subscription

ANNOUNCE_TOPIC = "/drill/announce"
#: a newcomer receives every node's latched announcement at once: keep them all
ANNOUNCE_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


class UniqueNameGuard:
    """Announce ``name`` for ``node``; call ``on_duplicate(message)`` if an earlier node has it.

    Parameters
    ----------
    node : rclpy.node.Node
    name : str
        The role name (``drill_plant``, a controller's name).
    on_duplicate : callable
        Called once, with a one-line explanation, when this node is the later of two.
    """

    def __init__(self, node: Node, name: str, on_duplicate: Callable[[str], None]) -> None:
        self.name = name
        self.created_ns = time.time_ns()
        self._on_duplicate = on_duplicate
        self._fired = False
        self.token = uuid.uuid4().hex  # tells our own announcement from another's
        self._pub = node.create_publisher(String, ANNOUNCE_TOPIC, LATCHED_QOS,
                                          event_callbacks=quiet_publisher())
        self._pub.publish(String(data=json.dumps({"name": name, "created_ns": self.created_ns,
                                                  "token": self.token})))
        node.create_subscription(String, ANNOUNCE_TOPIC, self._on_announce, ANNOUNCE_READER_QOS,
                                 event_callbacks=quiet_subscription())

    def _on_announce(self, msg: String) -> None:
        try:
            other = json.loads(msg.data)
            name, created, token = other["name"], int(other["created_ns"]), str(other["token"])
        except (ValueError, KeyError, TypeError):
            return
        if name != self.name or token == self.token:
            return
        if (created, token) < (self.created_ns, self.token) and not self._fired:
            self._fired = True
            self._on_duplicate(f"another node named {name!r} has run in this ROS domain since "
                               f"{(time.time_ns() - created) * 1e-9:.1f} s ago")

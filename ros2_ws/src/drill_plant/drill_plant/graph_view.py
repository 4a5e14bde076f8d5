"""What the plant asks of the ROS graph: who runs a controller, another plant, another clock.

Graph queries only (rclpy's graph cache, no messages): the plant node calls these at start-up,
for a strict switch, and once a second while it runs.
"""
from __future__ import annotations

from rclpy.node import Node

from .command_guard import UNKNOWN_NODE_NAME


#: what a controller may read: the state, the observer's estimate or the surface sensors (its
#: ``input``)
CONTROLLER_INPUTS = ("/drill/state", "/drill/state_estimate", "/drill/surface")


def controller_running(node: Node, name: str) -> bool:
    """A node of this name has a ``/drill/torque_cmd`` publisher and a subscription to one of the
    :data:`CONTROLLER_INPUTS`."""
    return (any(e.node_name == name
                for e in node.get_publishers_info_by_topic("/drill/torque_cmd"))
            and any(e.node_name == name for topic in CONTROLLER_INPUTS
                    for e in node.get_subscriptions_info_by_topic(topic)))


def readers_pending(node: Node, names: str, state_writer, surface=None) -> str | None:
    """Why the nodes ``names`` (comma-separated) cannot be counted on to read the first state yet
    (None: they can): each must show a reader of ``/drill/state`` or ``/drill/surface`` (the
    plant's ``surface`` stream, if any) in the graph, and each writer must be matched to every
    reader the graph shows of its topic."""
    names = [n.strip() for n in names.split(",") if n.strip()]
    if not names:
        return None
    writers = {"/drill/state": state_writer,
               **({"/drill/surface": surface.live} if surface else {})}
    readers = {t: node.get_subscriptions_info_by_topic(t) for t in writers}
    for name in names:
        if not any(e.node_name == name for infos in readers.values() for e in infos):
            return f"{name!r} reads none of {sorted(writers)} yet"
    for topic, pub in writers.items():
        if pub.get_subscription_count() < len(readers[topic]):
            return (
                f"{topic} reaches {pub.get_subscription_count()} of {len(readers[topic])} readers")
    return None


def other_plants(node: Node) -> int:
    """Plants in the domain besides this one (by node name, or by ``/drill/state`` writers)."""
    return max(node.get_node_names().count("drill_plant") - 1,
               node.count_publishers("/drill/state") - 1, 0)


def other_clock_writers(node: Node) -> list[str]:
    """Names of the nodes other than ``node`` that publish ``/clock`` (sorted)."""
    return sorted({e.node_name if e.node_name and e.node_name != UNKNOWN_NODE_NAME
                   else "<a node not yet named in discovery>"
                   for e in node.get_publishers_info_by_topic("/clock")
                   if e.node_name != node.get_name()})


def unmatched(node: Node, state_writer, command_reader) -> str | None:
    """Why the plant's streams are not yet matched to every compatible endpoint the graph shows
    (None: they are).

    Discovery puts a new controller in the graph before the plant's state writer is matched to its
    reader (and the plant's command reader to its writer): a strict switch waits for both.
    Counts, not identities (rclpy gives no matched-endpoint list); endpoints whose QoS can never
    match are not counted.
    """
    from rclpy.qos import QoSCompatibility, qos_check_compatible

    def compatible(pub_qos, sub_qos) -> bool:
        return qos_check_compatible(pub_qos, sub_qos)[0] != QoSCompatibility.ERROR
    readers = sum(compatible(state_writer.qos_profile, e.qos_profile)
                  for e in node.get_subscriptions_info_by_topic("/drill/state"))
    writers = sum(compatible(e.qos_profile, command_reader.qos_profile)
                  for e in node.get_publishers_info_by_topic("/drill/torque_cmd"))
    got_readers, got_writers = (state_writer.get_subscription_count(),
                                command_reader.get_publisher_count())
    if got_readers < readers or got_writers < writers:
        return (f"states reach {got_readers} of {readers} readers, commands come from "
                f"{got_writers} of {writers} writers")
    return None

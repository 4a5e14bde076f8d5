"""The QoS profiles of the drill topics, defined once for every node and tool.

Publishers of the control streams keep ``STREAM_DEPTH`` samples: a reliable
KEEP_LAST writer drops a sample a reader has not acknowledged once that many
newer ones exist, so the depth bounds how far a recorder may fall behind
without loss. A lockstep plant that expects a recorder never runs more than
``recorder_window`` (< ``STREAM_DEPTH``) states ahead of it.

The stream writers and the recorder are TRANSIENT_LOCAL: discovery is two
messages, one per direction, and either may be lost and repaired seconds later
(a lossy link); a volatile writer would then never send what it published before
it matched the recorder. Durable on both sides, the history reaches the recorder
whenever the match completes. Control readers stay volatile (a controller wants
the newest state, never the past).

Content filters stay writer-side (Fast DDS evaluates a reader's filter in each
writer whose liveliness lease is infinite, the default): a flood from a
controller that is not active then never leaves its writer, so it cannot fill
the plant's shared-memory port and crowd out the active controller (issue 14,
item 5; tried: with the filter in the plant's reader, a 20,000-command flood put
2 s of a realtime run in fallback). The price: a filter change reaches each
writer through discovery, so a lockstep run over a lossy link wants a
``lockstep_timeout`` longer than a discovery repair.
"""
from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_DEPTH = 512

#: subscriptions of the control loop: reliable, shallow (a controller answers the newest state)
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: publishers of states, clock and commands: reliable, deep enough for a lagging recorder
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the recorder's subscriptions to the streams: deeper than any writer's history, durable (a
#: volatile writer is incompatible: the recorder reports it and a run does not start without it)
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4 * STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the recorder's subscription to requests anyone may publish (``ros2 topic pub /drill/wob``): volatile
REQUEST_RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4 * STREAM_DEPTH,
                                reliability=ReliabilityPolicy.RELIABLE)
#: latched: a late joiner gets the last value (active controller, run status, recorder status)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def quiet_publisher() -> PublisherEventCallbacks:
    """Event callbacks for an auxiliary publisher: none.

    rclpy gives every endpoint two QoS-event handlers (incompatible QoS, incompatible type) that
    each executor wait visits; on a node of a dozen endpoints that is ~100 us per wait, a fifth of a
    lockstep step. The control streams keep rclpy's warnings; status, clock and announcement
    endpoints go without.
    """
    return PublisherEventCallbacks(use_default_callbacks=False)


def quiet_subscription() -> SubscriptionEventCallbacks:
    """Event callbacks for an auxiliary subscription: none (see :func:`quiet_publisher`)."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)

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

The stream writers offer a finite liveliness lease (``STREAM_LEASE``, a day: no
deadline a run could meet). Fast DDS evaluates a reader's content filter in the
writer only when the writer's lease is infinite (``DataWriterImpl::enable``),
and a writer learns a changed filter through discovery: after a live switch the
plant's new filter (``controller = 'smc3'``) reaches the incoming controller's
writer a discovery round-trip late, seconds on a lossy link, and until then the
writer drops the answers the plant waits for; the same writer-side path crashed a
controller once ("pure virtual method called"). With a finite lease the plant's
own reader filters, in C++, before its history: a flood from other publishers
still never enters it (issue 14, item 5), and a filter change is immediate.
"""
from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_DEPTH = 512
#: liveliness lease of the stream writers: finite, so content filters are evaluated reader-side
STREAM_LEASE = Duration(seconds=86400)

#: subscriptions of the control loop: reliable, shallow (a controller answers the newest state)
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: publishers of states, clock and commands: reliable, deep enough for a lagging recorder
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        liveliness_lease_duration=STREAM_LEASE)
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

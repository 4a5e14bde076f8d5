"""The QoS profiles of the drill topics, defined once for every node and tool.

Two paths, one per kind of reader:

* **Live streams** (``/drill/state``, ``/drill/torque_cmd``, ``/clock``) are reliable and
  VOLATILE: a late joiner (``ros2 topic echo``, which asks for what every publisher offers,
  ``ros2 bag record``, a Foxglove view, a controller started mid-run) gets what is published
  from its match on, never a burst of the past. ``/clock`` keeps one sample.
* **The record path** (``/drill/record/state``, ``/drill/record/torque_cmd``,
  ``/drill/record/clock``) is published by the plant alone, for the recorder alone:
  TRANSIENT_LOCAL with ``STREAM_DEPTH`` samples. It carries the same serialized bytes as the
  live state and clock, and every command the plant took from ``/drill/torque_cmd``. Discovery
  is two messages, one per direction, and either may be lost and repaired seconds later (a lossy
  link); durable on both sides, the history reaches the recorder whenever the match completes,
  and a controller never needs to match the recorder at all.

A reliable KEEP_LAST writer drops a sample a reader has not acknowledged once ``STREAM_DEPTH``
newer ones exist, so the depth bounds how far a recorder may fall behind without loss; a
lockstep plant that expects a recorder never runs more than ``recorder_window``
(< ``STREAM_DEPTH``) states ahead of it.

Content filters stay writer-side (Fast DDS evaluates a reader's filter in each writer whose
liveliness lease is infinite, the default): a flood from a controller that is not active never
leaves its writer, so it cannot fill the plant's shared-memory port and crowd out the active
controller (measured: with the filter in the plant's reader, a 20,000-command flood put 2 s of
a realtime run in fallback). A filter change reaches each writer through discovery, so a
lockstep run over a lossy link wants a ``lockstep_timeout`` longer than a discovery repair.
"""
from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_DEPTH = 512

#: subscriptions of the control loop: reliable, shallow (a controller answers the newest state)
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)
#: writers of the live state and command streams: reliable, volatile (no history for late joiners)
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE)
#: the writer of the live /clock: the newest time only
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE)
#: a tool or test that watches the live streams and wants every sample from its match on
WATCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4 * STREAM_DEPTH,
                       reliability=ReliabilityPolicy.RELIABLE)
#: the plant's writers of the record path: durable, deep enough for a lagging recorder
RECORD_STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the recorder's readers of the record path: deeper than any writer's history, durable
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4 * STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the recorder's subscription to requests anyone may publish (``ros2 topic pub /drill/wob``):
#: volatile
REQUEST_RECORD_QOS = WATCH_QOS
#: latched: a late joiner gets the last value (active controller, run status, recorder status)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: live topic -> the record-path topic the plant republishes it on
RECORD_TOPICS = {"/drill/state": "/drill/record/state",
                 "/drill/torque_cmd": "/drill/record/torque_cmd",
                 "/clock": "/drill/record/clock", "/drill/surface": "/drill/record/surface",
                 "/drill/telemetry": "/drill/record/telemetry",
                 "/drill/state_estimate": "/drill/record/state_estimate",
                 "/drill/state_estimate/uncertainty": "/drill/record/state_estimate/uncertainty"}


def quiet_publisher() -> PublisherEventCallbacks:
    """Event callbacks for an auxiliary publisher: none.

    rclpy gives every endpoint two QoS-event handlers (incompatible QoS, incompatible type) that
    each executor wait visits; on a node of a dozen endpoints that is ~100 us per wait, a fifth of
    a lockstep step. The control streams keep rclpy's warnings; status, clock and announcement
    endpoints go without.
    """
    return PublisherEventCallbacks(use_default_callbacks=False)


def quiet_subscription() -> SubscriptionEventCallbacks:
    """Event callbacks for an auxiliary subscription: none (see :func:`quiet_publisher`)."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)

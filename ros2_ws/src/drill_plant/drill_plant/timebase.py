"""Simulated time <-> ROS stamps, in one place.

The plant keys time by its period index k (t_k = k * control_period); on the
wire a time is a ``builtin_interfaces/Time`` of integer nanoseconds
(``rclpy.time.Time``), so a stamp round-trips to the nearest nanosecond.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # ROS types only where a stamp is made or read: wire_time is ROS-free
    from builtin_interfaces.msg import Time as TimeMsg


def to_nanoseconds(t: float) -> int:
    """Seconds -> integer nanoseconds (nearest)."""
    return int(round(t * 1e9))


def wire_time(t: float) -> float:
    """The time a node reads back from the stamp of ``t``: ``from_stamp(to_stamp(t))``, bit for bit
    (offline loops give their laws this time, so a law sees what it sees through the graph)."""
    ns = to_nanoseconds(t)
    return ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9


def to_stamp(t: float) -> TimeMsg:
    """Seconds -> ``builtin_interfaces/Time``."""
    from rclpy.time import Time
    return Time(nanoseconds=to_nanoseconds(t)).to_msg()


def stamp_parts(t: float) -> tuple[int, int]:
    """Seconds -> the (sec, nanosec) of :func:`to_stamp`, without building the message."""
    return divmod(to_nanoseconds(t), 1_000_000_000)


def from_stamp(stamp: TimeMsg) -> float:
    """``builtin_interfaces/Time`` -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_nanoseconds(stamp: TimeMsg) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds (exact)."""
    from rclpy.time import Time
    return Time.from_msg(stamp).nanoseconds

"""Simulated time <-> ROS stamps, in one place.

The plant keys time by its period index k (t_k = k * control_period); on the
wire a time is a ``builtin_interfaces/Time`` of integer nanoseconds
(``rclpy.time.Time``), so a stamp round-trips to the nearest nanosecond.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.time import Time


def to_nanoseconds(t: float) -> int:
    """Seconds -> integer nanoseconds (nearest)."""
    return int(round(t * 1e9))


def to_stamp(t: float) -> TimeMsg:
    """Seconds -> ``builtin_interfaces/Time``."""
    return Time(nanoseconds=to_nanoseconds(t)).to_msg()


def from_stamp(stamp: TimeMsg) -> float:
    """``builtin_interfaces/Time`` -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_nanoseconds(stamp: TimeMsg) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds (exact)."""
    return Time.from_msg(stamp).nanoseconds

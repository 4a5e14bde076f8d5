"""The name rule of controllers and nodes (ROS-free: scenarios check names without rclpy)."""
from __future__ import annotations

import re

NAME_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")


def check_name(what: str, name: object) -> str | None:
    """Reason why ``name`` is not a valid controller/node name, or None."""
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        shown = repr(name) if len(repr(name)) <= 40 else repr(name)[:37] + "...'"
        return (f"{what} must be a node name (a letter, then letters, digits or _; at most 64 "
                f"characters), got {shown}")
    return None

"""What a request to a running plant may ask: one validator per quantity, one limit each.

Every path that changes a running plant (the ``/drill/wob`` topic, the
``/drill/set_weight_on_bit`` and ``/drill/switch_controller`` services, a scenario's
timeline, the live view, which forwards to the services) checks its numbers here, so
a value refused on one path is refused on all of them with the same reason.
"""
from __future__ import annotations

import math
from typing import Callable

#: largest weight on bit a plant accepts by default [N] (``max_weight_on_bit``): about the
#: buoyed weight of the heaviest bottom-hole assemblies
MAX_WEIGHT_ON_BIT = 500e3
#: latest simulated time a request may name [s] (about 30 years: anything later is a typo)
MAX_EVENT_TIME = 1e9


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def weight_on_bit_error(value: object, limit: float = MAX_WEIGHT_ON_BIT) -> str | None:
    """Why ``value`` [N] is not an acceptable weight on bit (None: it is)."""
    if not _is_number(value) or not math.isfinite(value):
        return f"weight on bit must be a finite number [N], got {value!r}"
    if value < 0:
        return f"weight on bit must be >= 0 N, got {value:g} N"
    if value > limit:
        return f"weight on bit {value:g} N above the limit {limit:g} N"
    return None


def event_time_error(name: str, value: object) -> str | None:
    """Why ``value`` [s] is not an acceptable simulated time for a scheduled request (None: it is).

    A time before the plant's present means "at the next step"; it must still be a finite number
    no later than :data:`MAX_EVENT_TIME`.
    """
    if not _is_number(value) or not math.isfinite(value):
        return f"{name} must be a finite number of simulated seconds, got {value!r}"
    if value > MAX_EVENT_TIME:
        return f"{name} {value:g} s is later than {MAX_EVENT_TIME:g} s of simulated time"
    return None


def switch_refusal(activate: str, deactivate: str, active: str, strict: bool, activate_at: object,
                   running: Callable[[str], bool], namesakes: Callable[[str], int],
                   matching: Callable[[str], str | None] | None = None) -> str | None:
    """Why a ``/drill/switch_controller`` request is refused (None: it is accepted).

    The rules of ros2_control's SwitchController, for a plant that always has one active
    controller: a strict request names the active controller if it names one to deactivate,
    and activates a controller that is running (its command publisher and state subscription
    are in the graph: ``running(name)``) under a name no other node has (``namesakes(name)``);
    a best-effort request only needs a valid name and time. ``matching(name)`` says what is not
    yet matched between the plant and the graph's endpoints (None: all matched).
    """
    from .node_main import check_name
    if deactivate and deactivate != active and strict:
        return f"{deactivate!r} is not active ({active!r} is)"
    if not activate:
        return ("nothing to activate (a plant always has one active controller: activate the "
                "fallback controller instead)")
    reason = check_name("activate_controller",
                        activate) or event_time_error("activate_at", activate_at)
    if reason:
        return reason
    if strict and not running(activate):
        return (f"controller {activate!r} is not running (strict switch: its command publisher "
                "and state subscription are not in the graph)")
    if strict and namesakes(activate) > 1:
        return f"{namesakes(activate)} nodes are named {activate!r}"
    pending = matching(activate) if strict and matching is not None else None
    if pending:
        return (f"controller {activate!r} is not running with the plant yet (in the graph, not "
                f"yet matched: {pending}); retry")
    return None

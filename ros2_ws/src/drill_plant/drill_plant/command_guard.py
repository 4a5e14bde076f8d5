"""Which commands a plant trusts, without ROS: the sender's identity and the answer's timing.

A command counts only if it names the active controller, comes from a publisher of the node
of that name, and answers the newest state once (:class:`drill_plant.runtime.PlantRuntime`
judges the sequence). The node gives this module what DDS told it: the publisher's GID, the
graph's publishers, the message's stamp and reception time.
"""
from __future__ import annotations

from typing import Callable, Iterable

#: what the graph calls a node whose endpoint is discovered before its name (rmw graph cache)
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"


class CommandGuard:
    """Sender identities (publisher GID -> node name) and the impostors seen.

    Parameters
    ----------
    publishers : callable
        Returns the graph's (endpoint GID, node name) pairs of ``/drill/torque_cmd`` writers.
    """

    def __init__(self, publishers: Callable[[], Iterable[tuple[bytes, str]]]) -> None:
        self._publishers = publishers
        self._senders: dict[bytes, str] = {}
        self._spoofers: set[tuple[str, str | None]] = set()

    def sender(self, gid: bytes | None) -> str | None:
        """Node name of the publisher with this GID (None: not in the graph yet)."""
        if not gid:
            return None
        key = bytes(gid)[:16]
        if key not in self._senders:
            # merge, never replace: a graph query taken mid-update must not forget a known
            # publisher; an endpoint seen before its node's name is looked up again later
            self._senders.update({bytes(g)[:16]: name for g, name in self._publishers()
                                  if name and name != UNKNOWN_NODE_NAME})
        return self._senders.get(key)

    def first_impostor(self, claimed: str, sender: str | None) -> bool:
        """Note a command in the name of ``claimed`` from ``sender``; True the first time the pair
        is seen."""
        first = (claimed, sender) not in self._spoofers
        self._spoofers.add((claimed, sender))
        return first


def premature(answers: int, newest: int, stamp_ns: int, state_ns: int, received_ns: int | None,
              published_ns: int) -> bool:
    """An answer to the newest state that was sent before that state existed.

    An answer copies the header of the state it answers: one sent earlier carries another
    state's stamp, or was received (this host's clock) before the state was published. A
    sender's source timestamp is another host's clock and is never compared with ours.
    """
    return answers == newest and (stamp_ns != state_ns
                                  or bool(received_ns and received_ns < published_ns))


#: when the plant's command subscription carries its content filter (parameter command_filter)
COMMAND_FILTER_MODES = ("auto", "always")


def filtered_from_start(mode: str, lockstep: bool) -> bool:
    """Whether the plant's command subscription is created with its content filter.

    Fast DDS evaluates a reader's filter in the writer, deserializing every sample it writes: a
    command's publish call takes about 35 us longer, on the lockstep loop's critical path
    (docs/ros_graph.md). A realtime plant filters from the start: a flood must never push the
    active controller's answer out of its queue, where a lost answer is a fallback. In ``auto``
    a lockstep plant filters once there is something to keep out (:func:`needs_filter`): until
    then its one command writer is the active controller, and a lost answer would be resent,
    never a fallback.
    """
    return mode == "always" or not lockstep


def needs_filter(writers_matched: int, controller: str | None = None,
                 allowed: tuple[str, ...] = ()) -> bool:
    """A plant without its filter needs it: more than one command writer is matched, or a command
    came from a controller other than ``allowed`` (the active one and those a switch will
    activate)."""
    return writers_matched > 1 or (controller is not None and controller not in allowed)


def filter_expression(names: list[str]) -> tuple[str, list[str]]:
    """DDS content filter (expression, parameters) passing the commands of ``names`` only (at most
    100)."""
    names = list(dict.fromkeys(names))[:100]
    return " OR ".join(f"controller = %{i}" for i in range(len(names))), [f"'{n}'" for n in names]


def command_filter(names: list[str]):
    """The plant's command subscription filter: only these controllers' commands enter its queue,
    so others cannot crowd the active one out (rclpy ``ContentFilterOptions``)."""
    from rclpy.subscription_content_filter_options import ContentFilterOptions
    expression, params = filter_expression(names)
    return ContentFilterOptions(filter_expression=expression, expression_parameters=params)

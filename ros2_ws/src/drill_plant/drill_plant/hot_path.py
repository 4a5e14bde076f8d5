"""What a node's loop waits for each step, waited for without rclpy's executor.

rclpy's ``SingleThreadedExecutor`` builds its wait set anew on every spin from every entity of
the node (services, timers, QoS-event handlers, guard conditions), in Python, and wakes once more
after each callback (the callback's guard condition). A realtime plant's steps are
:class:`PacedSteps`: the loop sleeps until the pacer's next due time and takes the step itself,
instead of an rclpy timer ticking through the executor at whatever phase it has against the
pacer's grid. :class:`HotSubscription` waits on one subscription in a wait set of its own, built
once, and hands what it takes to the node: both sides of the benchmark's bare ping-pong (the
cheapest wait rclpy offers: the transport's limit).
:func:`drill_plant.node_main.spin` alternates a node's ``hot_path`` with the executor so that
every other entity is still served within :data:`FULL_SPIN_PERIOD` of wall time.
"""
from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

#: longest wall time [s] the hot subscription is served alone while it is busy: services, timers
#: and the other subscriptions wait at most this long
FULL_SPIN_PERIOD = 0.005


class HotSubscription:
    """Wait on one subscription, take what came, hand it to the node.

    Parameters
    ----------
    subscription : rclpy.subscription.Subscription
        The subscription of the step (the ping-pong's states or commands).
    context : rclpy.context.Context
        The node's context.
    active : callable
        True while the node waits for this subscription above all; otherwise the loop is the
        executor's alone.
    take : callable, optional
        Takes and handles the messages that arrived; default: one message to the subscription's
        callback.
    """

    def __init__(self, subscription: Subscription, context: Any,
                 active: Callable[[], bool] = lambda: True,
                 take: Callable[[], Any] | None = None) -> None:
        self.subscription = subscription
        self.active = active
        self._context = context
        self._take = take or self._take_one
        with context.handle:
            self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)

    def spin_timeout(self, now: float) -> float:
        """How long the executor may wait when it spins while this subscription is awaited [s]:
        not at all.

        The executor's spin serves whatever else is ready and returns; the message awaited is
        then taken here. Waiting in the executor instead would take it through the executor's
        own wait and dispatch, which rebuild the wait set of every entity of the node (about
        0.2 ms on the plant, measured): a lockstep step paid that every ``FULL_SPIN_PERIOD``.
        """
        return 0.0

    def wait(self, timeout: float) -> bool:
        """Wait at most ``timeout`` wall seconds for a message; True if one came and was handled.

        Raises
        ------
        ExternalShutdownException
            The context was shut down (a signal) during the wait.
        """
        sub, ws = self.subscription.handle, self._wait_set
        with sub, self._context.handle:
            ws.clear_entities()
            ws.add_subscription(sub)
            ws.wait(max(int(timeout * 1e9), 0))
            ready = ws.is_ready("subscription", 0)
        if not self._context.ok():
            raise ExternalShutdownException()
        if not ready:
            return False
        self._take()
        return True

    def _take_one(self) -> None:
        sub = self.subscription
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        if sub._callback_type is Subscription.CallbackType.MessageOnly:
            sub.callback(taken[0])
        else:
            sub.callback(*taken)

    def close(self) -> None:
        """Release the wait set (before the node is destroyed)."""
        self._wait_set.destroy_when_not_in_use()


class PacedSteps:
    """A realtime plant's steps, taken by the node's loop at the pacer's due times.

    Parameters
    ----------
    due : callable
        Wall time the next step is due [s, monotonic]
        (:meth:`drill_plant.pacing.RealtimePacer.due`).
    step : callable
        Takes the step (the pacer still decides whether one is due: at most one per slot).
    active : callable
        True while the run is paced (running, clock started); otherwise the plant's timer ticks.
    wall_period : float
        Wall time between two steps [s]; the executor's spins end half of it (at most 2 ms) before
        the next step is due.
    """

    def __init__(self, due: Callable[[], float], step: Callable[[], Any],
                 active: Callable[[], bool], wall_period: float) -> None:
        self._due, self._step, self.active = due, step, active
        self._margin = min(0.5 * float(wall_period), 0.002)

    def spin_timeout(self, now: float) -> float:
        """How long the executor may wait when it spins [s]: until shortly before the next step."""
        return max(0.0, min(0.1, self._due() - now - self._margin))

    def wait(self, timeout: float) -> bool:
        """Sleep until the next step is due and take it, if it is due within ``timeout`` [s]."""
        left = self._due() - time.monotonic()
        if left > timeout:
            return False
        if left > 0:
            time.sleep(left)
        self._step()
        return True

    def close(self) -> None:
        """Nothing to release (the loop's ``hot_path`` protocol)."""

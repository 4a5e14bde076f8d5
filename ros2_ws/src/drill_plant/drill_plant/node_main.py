"""What every node of the project shares: ``main()``, parameter declaration, names.

``run_node`` builds the node (a bad configuration exits with code 2 and one line
naming the parameter), spins it until shutdown or until ``done(node)``, catches
Ctrl-C and SIGTERM (``KeyboardInterrupt`` / ``ExternalShutdownException``), and
shuts the executor down before rclpy (otherwise the process aborts on exit). A node with a
``hot_path`` has what it waits for each step waited for without the executor while it is active
(:mod:`drill_plant.hot_path`: a realtime plant's steps at their due times), and the executor spun
for everything else at least every ``FULL_SPIN_PERIOD`` of wall time and whenever the hot path is
idle for that long. Once shutting down, further SIGINT/SIGTERM are ignored (a recorder finishes
its bag). The exit code is the node's ``exit_code`` attribute (0 if it has none).

``declare_parameters`` declares every parameter with a descriptor (description,
range, read-only) and accepts an integer where a float is declared, as users
type them (``-p publish_rate:=100``).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from .hot_path import FULL_SPIN_PERIOD
from .names import NAME_PATTERN, check_name  # noqa: F401 - the nodes' name rule, re-exported

#: a controller (node) name: what ROS accepts as a node name, and short enough to copy into every
#: state


class ConfigurationError(ValueError):
    """A node's parameters are invalid; the message names the parameter."""


class LogThrottle:
    """At most one log line per ``period`` wall seconds; ``if throttle(): logger.warning(...)``.

    Decided before the logger is called: rclpy's ``throttle_duration_sec`` inspects the caller's
    source file on every call (about 1 ms, measured here), too slow for a path taken every step.
    """

    def __init__(self, period: float = 1.0) -> None:
        self.period = float(period)
        self._last = -math.inf

    def __call__(self) -> bool:
        """True at most once a period: log now."""
        now = time.monotonic()
        if now - self._last < self.period:
            return False
        self._last = now
        return True


@dataclass(frozen=True)
class Param:
    """A node parameter: default, description, and what may change it.

    Attributes
    ----------
    default : bool, int, float, str or list of str
        Also fixes the type (an integer is accepted for a float).
    description : str
        With its SI unit in brackets.
    read_only : bool
        True where a change while running is not supported (``ros2 param set`` is refused).
    minimum, maximum : float, optional
        Range published in the descriptor and checked at declaration.
    """

    default: Any
    description: str
    read_only: bool = True
    minimum: float | None = None
    maximum: float | None = None

    def descriptor(self) -> ParameterDescriptor:
        """The ROS parameter descriptor: description, read-only, range (floating or integer)."""
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.minimum is not None or self.maximum is not None:
            lo = -math.inf if self.minimum is None else self.minimum
            hi = math.inf if self.maximum is None else self.maximum
            if isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi))]
            elif isinstance(self.default, int) and not isinstance(self.default, bool):
                d.integer_range = [IntegerRange(from_value=int(max(lo, -2**63)),
                                                to_value=int(min(hi, 2**63 - 1)))]
        return d


_TYPE_NAMES = {bool: "a boolean (true/false)", int: "an integer", float: "a number",
               str: "a string", list: "a list"}


def declare_parameters(node: Node, spec: Mapping[str, Param]) -> dict[str, Any]:
    """Declare ``spec`` on ``node``; return the values.

    Raises
    ------
    ConfigurationError
        One line naming the parameter: wrong type or outside its range.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    floats = _float_parameters(node)
    values = {}
    for name, p in spec.items():
        given = overrides.get(name)
        if isinstance(p.default,
                      float) and given is not None and given.type_ == Parameter.Type.INTEGER:
            # users type -p publish_rate:=100; rclpy would refuse the integer
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
        try:
            node.declare_parameter(name, p.default, p.descriptor())
        except InvalidParameterTypeException:
            raise ConfigurationError(
                f"parameter {name} must be "
                f"{_TYPE_NAMES.get(type(p.default), type(p.default).__name__)}, got "
                f"{overrides[name].value!r}") from None
        except InvalidParameterValueException:
            raise ConfigurationError(
                f"parameter {name} must be in [{'-inf' if p.minimum is None else p.minimum}, "
                f"{'inf' if p.maximum is None else p.maximum}], got "
                f"{overrides[name].value!r}") from None
        values[name] = node.get_parameter(name).value
        if isinstance(p.default, float):
            floats.add(name)
    return values


def _float_parameters(node: Node) -> set[str]:
    """Names of the node's float parameters; ``ros2 param set`` with an integer is converted for
    them."""
    if not hasattr(node, "_drill_float_parameters"):
        node._drill_float_parameters = set()

        def coerce(params: list) -> list:
            return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                    if p.name in node._drill_float_parameters and p.type_ == Parameter.Type.INTEGER
                    else p for p in params]
        node.add_pre_set_parameters_callback(coerce)
    return node._drill_float_parameters


#: the executors a node may spin in (its ``executor_kind`` attribute; default single_threaded)
EXECUTORS = ("single_threaded", "events")


def make_executor(kind: str = "single_threaded"):
    """The executor ``kind`` names: rclpy's ``SingleThreadedExecutor``, or ``events``: rclpy's
    ``rclpy.experimental.EventsExecutor`` (its wait and dispatch in C++; experimental in rclpy)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind != "single_threaded":
        raise ValueError(f"executor must be one of {list(EXECUTORS)}, got {kind!r}")
    return SingleThreadedExecutor()


def run_node(make_node: Callable[[], Node], prog: str, config_errors: tuple = (ValueError,),
             done: Callable[[Node], bool] = lambda node: False,
             on_exit: Callable[[Node, SingleThreadedExecutor], None] | None = None,
             argv: Sequence[str] | None = None) -> int:
    """Build, spin and shut down one node; return the process exit code."""
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    try:
        node = make_node()
    except config_errors as exc:
        print(f"{prog}: bad parameters: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        rclpy.try_shutdown()
        return 0
    try:
        if not rclpy.ok():
            raise ExternalShutdownException()
        executor = make_executor(getattr(node, "executor_kind", "single_threaded"))
    except Exception:
        if rclpy.ok():
            raise
        # a signal between building the node and its executor: that is the shutdown
        _ignore_signals()
        code = int(getattr(node, "exit_code", 0))
        node.destroy_node()
        rclpy.try_shutdown()
        return code
    executor.add_node(node)
    try:
        spin(executor, node, done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a callback that ran while a signal shut the context down: that is the shutdown, not an
        # error
    finally:
        # shutting down is not interrupted: a second Ctrl-C (launch forwards one) or a SIGTERM
        # while a recorder finishes its bag would cost the bag
        _ignore_signals()
        if on_exit is not None:
            on_exit(node, executor)
        if getattr(node, "hot_path", None) is not None:
            node.hot_path.close()
        executor.shutdown()
        code = int(getattr(node, "exit_code", 0))
        node.destroy_node()
        rclpy.try_shutdown()
        _ignore_signals()  # rclpy restores the handlers it found when it installed its own
    return code


def spin(executor: SingleThreadedExecutor, node: Node, done: Callable[[Node], bool]) -> None:
    """Spin ``node`` until its context shuts down or ``done(node)``; its ``hot_path``, while
    active, is waited on alone between the executor's spins (module docstring)."""
    last_full_spin = time.monotonic()
    while node.context.ok() and not done(node):
        hot = getattr(node, "hot_path", None)
        timeout = 0.1
        if hot is not None and hot.active():
            left = FULL_SPIN_PERIOD - (time.monotonic() - last_full_spin)
            if left > 0 and hot.wait(left):
                continue
            timeout = hot.spin_timeout(time.monotonic())
        executor.spin_once(timeout_sec=timeout)
        last_full_spin = time.monotonic()


def _ignore_signals() -> None:
    """From here on SIGINT and SIGTERM do nothing: the process is on its way out."""
    import signal
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except ValueError:  # not the main thread (a node run in-process by a test)
            return

"""The ``main()`` of every node of the project, in the style of ros2/examples.

Builds the node (a bad configuration exits with code 2 and the message),
spins it until shutdown or until ``done(node)``, catches Ctrl-C
(``KeyboardInterrupt`` / ``ExternalShutdownException``), and shuts the
executor down before rclpy (otherwise the process aborts on exit).
"""
from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], prog: str, config_errors: tuple = (ValueError,),
             done: Callable[[Node], bool] = lambda node: False,
             on_exit: Callable[[Node, SingleThreadedExecutor], None] | None = None,
             argv: Sequence[str] | None = None) -> int:
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    try:
        node = make_node()
    except config_errors as exc:
        print(f"{prog}: bad parameters: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not done(node):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if on_exit is not None:
            on_exit(node, executor)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0

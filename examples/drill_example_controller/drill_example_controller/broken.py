"""``ros2 run drill_example_controller broken_pi FAULT``: the contract's example with one fault.

Each breaks one clause of docs/controller_contract.md, for the conformance check to catch:

* ``twice``: every state is answered by two commands;
* ``sequence``: the answer names the next state's sequence number;
* ``late``: the answer leaves 5 ms after the state came (too late at 1 kHz, in time at 100 Hz);
* ``carry``: a new run is not noticed: the integral of the last run carries over.
"""
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from .my_pi import TablePI

FAULTS = ("twice", "sequence", "late", "carry")


class _Writer:
    """The command writer, with the fault in its publish."""

    def __init__(self, pub, fault):
        self.pub, self.fault = pub, fault

    def publish(self, msg):
        if self.fault == "sequence":
            msg.state_sequence += 1
        if self.fault == "late":
            time.sleep(0.005)
        self.pub.publish(msg)
        if self.fault == "twice":
            self.pub.publish(msg)


class BrokenPI(TablePI):
    """The example PI with one contract fault (``fault``), for the conformance check's tests."""

    def __init__(self, fault):
        super().__init__()
        self.fault = fault

    def offer(self, heard=False):
        super().offer(heard)
        if self.pub is not None and not isinstance(self.pub, _Writer):
            self.pub = _Writer(self.pub, self.fault)

    def forget(self):
        if self.fault != "carry":
            super().forget()


def main():
    args = remove_ros_args(sys.argv)[1:]
    if len(args) != 1 or args[0] not in FAULTS:
        print(f"usage: broken_pi {{{','.join(FAULTS)}}} [--ros-args ...]", file=sys.stderr)
        return 2
    rclpy.init()
    try:
        rclpy.spin(BrokenPI(args[0]))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass                                           # Ctrl-C, SIGTERM: a clean exit
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

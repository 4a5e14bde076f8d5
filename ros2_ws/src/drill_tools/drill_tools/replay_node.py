"""Replay: ``ros2 run drill_tools replay bags/<name> [--rate 2] [--topics /drill/state] ...``.

Options: ``--remap a:=b``, ``--loop``, ``--wait-subscribers 1``.

Republishes the recorded messages (the stored CDR bytes, unchanged) with
their original timing scaled by ``--rate``; ``/clock`` comes from the bag. Each
stream is offered as the live graph offers it (reliable, volatile: a replay is a
live source, not a history). Graph-internal topics (``/parameter_events``,
``/rosout``) are not replayed unless ``--topics`` names them.
"""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from drill_plant.tool_main import tool_description

from .bag import BagError, read_raw
from .recorder_node import REPLAY_QOS, TOPICS

#: recorded, but part of the recording graph's own machinery: replayed only when asked for by name
GRAPH_INTERNAL = ("/parameter_events", "/rosout")
#: longest uninterrupted sleep between two messages [s]: a signal is answered within it
SLEEP_SLICE = 0.1
#: playback speed factors accepted besides 0 (as fast as possible)
RATE_RANGE = (1e-3, 1e3)
#: a wait for the next message longer than this [s, wall] is announced (a gap in the bag's log
#: times)
LONG_GAP = 10.0


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_tools replay BAG [--rate R]``: republish a bag's stored bytes."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("bag")
    ap.add_argument("--rate", type=float, default=1.0,
                    help="playback speed factor (0: as fast as possible)")
    ap.add_argument("--topics", nargs="*", default=None,
                    help="topics to replay (default: every recorded drill topic, not "
                         f"{', '.join(GRAPH_INTERNAL)})")
    ap.add_argument("--remap", nargs="*", default=[], help="from:=to topic remappings")
    ap.add_argument("--loop", action="store_true")
    ap.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                    help="start once N subscribers are matched on a replayed topic (default: "
                         "start after 1 s of discovery)")
    ap.add_argument("--wait-timeout", type=float, default=30.0,
                    help="longest wait for --wait-subscribers [s]")
    args, ros_args = ap.parse_known_args(argv if argv is not None else sys.argv[1:])
    if not (args.rate == 0 or RATE_RANGE[0] <= args.rate <= RATE_RANGE[1]):
        print(f"replay: --rate must be 0 (as fast as possible) or in [{RATE_RANGE[0]:g}, "
              f"{RATE_RANGE[1]:g}], got {args.rate}", file=sys.stderr)
        return 2
    if not 0 <= args.wait_subscribers <= 1000 or not 0 < args.wait_timeout <= 3600:
        print("replay: --wait-subscribers must be in [0, 1000] and --wait-timeout in (0, 3600] s",
              file=sys.stderr)
        return 2
    wanted = args.topics if args.topics is not None else [t for t in TOPICS
                                                          if t not in GRAPH_INTERNAL]
    try:
        bad_remap = [r for r in args.remap if ":=" not in r]
        if bad_remap:
            raise BagError(f"--remap needs from:=to, got {bad_remap}")
        unknown = sorted(set(wanted) - set(TOPICS))
        if unknown:
            raise BagError(f"cannot replay {unknown}: replayable topics are {sorted(TOPICS)}")
        msgs = read_raw(args.bag, wanted, {t: TOPICS[t][0] for t in wanted})
        if not msgs:
            have = sorted({t for _, t, _ in read_raw(args.bag)})
            raise BagError(f"no messages of {wanted} in {args.bag} (it has: {have})" if have
                           else f"{args.bag} holds no messages")
    except BagError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    remap = dict(r.split(":=", 1) for r in args.remap)
    rclpy.init(args=["replay", *ros_args])
    node = rclpy.create_node("drill_replay")
    pubs = {}
    for topic in {t for _, t, _ in msgs}:
        if topic in TOPICS:
            pubs[topic] = node.create_publisher(TOPICS[topic][0], remap.get(topic, topic),
                                                REPLAY_QOS[topic])
    if args.wait_subscribers > 0:
        deadline = time.monotonic() + args.wait_timeout
        while max(p.get_subscription_count() for p in pubs.values()) < args.wait_subscribers:
            if time.monotonic() > deadline:
                print(f"replay: fewer than {args.wait_subscribers} subscriber(s) after "
                      f"{args.wait_timeout:g} s", file=sys.stderr)
                node.destroy_node()
                rclpy.try_shutdown()
                return 3
            rclpy.spin_once(node, timeout_sec=0.05)
    else:
        # discovery: without --wait-subscribers a replay cannot know who will listen
        time.sleep(1.0)
    acked = False
    try:
        while True:
            t0_bag, t0 = msgs[0][0], time.monotonic()
            for t, topic, data in msgs:
                if topic not in pubs:
                    continue
                if args.rate > 0:
                    delay = (t - t0_bag) * 1e-9 / args.rate - (time.monotonic() - t0)
                    if delay > LONG_GAP:
                        print(f"replay: the next {topic} message is {delay:.3g} s away (a gap in "
                              "the bag's log times; Ctrl-C ends the "
                              "replay)", file=sys.stderr, flush=True)
                    while rclpy.ok() and delay > 0:
                        time.sleep(min(delay, SLEEP_SLICE))
                        delay = (t - t0_bag) * 1e-9 / args.rate - (time.monotonic() - t0)
                if not rclpy.ok():
                    break
                pubs[topic].publish(data)  # the stored bytes, unchanged
                if args.wait_subscribers > 0 and not acked:
                    # matched on our side is not matched on theirs: the first message acknowledged
                    # by every subscriber means they all receive the rest (timing restarts after
                    # it)
                    pubs[topic].wait_for_all_acked(Duration(seconds=args.wait_timeout))
                    acked, t0 = True, time.monotonic() - ((t - t0_bag) * 1e-9 / args.rate
                                                          if args.rate > 0 else 0)
            if not args.loop or not rclpy.ok():
                break
        # every message reaches the subscribers matched now before the publishers go away
        # (not after a signal: the context is shut down and the user asked to stop)
        for pub in pubs.values():
            if rclpy.ok():
                pub.wait_for_all_acked(Duration(seconds=args.wait_timeout))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

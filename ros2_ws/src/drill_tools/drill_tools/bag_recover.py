"""Rebuild a bag whose recorder was killed: ``ros2 run drill_tools bag_recover bags/<name> [--out
DIR]``.

Keeps every complete record of the truncated MCAP (data up to the last
written chunk), writes a new MCAP with summary and indexes, and a fresh
metadata.yaml.
"""
from __future__ import annotations

import argparse
import sys

from .bag import BagError, bag_summary, recover
from drill_plant.tool_main import interruptible, tool_description


@interruptible("bag_recover")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_tools bag_recover BAG``: rebuild a killed recorder's bag (module
    docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("bag", help="bag folder (or .mcap file)")
    ap.add_argument("--out", default=None,
                    help="folder of the recovered bag (default <bag>_recovered)")
    args = ap.parse_args(argv)
    try:
        folder, count = recover(args.bag, args.out)
    except (BagError, OSError) as exc:
        print(f"bag_recover: {exc}", file=sys.stderr)
        return 1
    print(f"recovered {count} messages into {folder}: {bag_summary(folder)['topics']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Cost of a plugin law (sampled from Python) against a compiled law, on the paper's Fig. 9
timeline.

    . scripts/env.sh && python scripts/bench_plugin.py [--repeat 3]

Runs ``run_offline`` of fig9_smc3 (the compiled SMC-III) and of the same timeline with the example
plugin law ``damped_pi`` (examples/drill_example_law), each ``--repeat`` times after a warm-up, and
prints the mean wall time of each and their ratio (docs/controller_contract.md quotes it).
"""
from __future__ import annotations

import argparse
import time

from drill_bringup.scenario import load_scenario, run_offline, scenario_from_dict
from drill_plant.tool_main import tool_description


def plugin_fig9():
    data = load_scenario("fig9_smc3").to_dict()
    data["controllers"] = {"constant": data["controllers"]["constant"],
                           "damped_pi": {"law": "damped_pi", "params": {"target_speed": 3.0}}}
    data["timeline"] = [{"time": 0.0, "activate": "constant"},
                        {"time": 33.0, "activate": "damped_pi"}]
    return scenario_from_dict(data)


def mean_time(sc, repeat: int) -> float:
    run_offline(sc)
    t0 = time.perf_counter()
    for _ in range(repeat):
        run_offline(sc)
    return (time.perf_counter() - t0) / repeat


def main() -> int:
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    compiled = mean_time(load_scenario("fig9_smc3"), args.repeat)
    plugin = mean_time(plugin_fig9(), args.repeat)
    print(f"fig9 timeline, 200 s at 10 ms: compiled smc3 {compiled:.3f} s, plugin damped_pi "
          f"{plugin:.3f} s, ratio {plugin / compiled:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

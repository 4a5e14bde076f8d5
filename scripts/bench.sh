#!/usr/bin/env bash
# Every benchmark, ratios against same-run baselines; writes docs/benchmarks.md and .json (~6 min).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
ros2_ws/install/drill_bringup/lib/drill_bringup/bench --out docs "$@"

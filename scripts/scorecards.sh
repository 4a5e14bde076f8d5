#!/usr/bin/env bash
# The example scorecards of docs/scorecard.md, from a fresh clone: the example plugin law
# (offline, about 2 minutes) and the contract's example node through the graph (about 8 minutes).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"
S=ros2_ws/install/drill_studies/lib/drill_studies
"$S/scorecard" damped_pi --out docs/scorecard/damped_pi
ros2_ws/install/drill_example_controller/lib/drill_example_controller/my_pi >/tmp/scorecard_my_pi_$$.log 2>&1 &
node=$!
trap 'kill "$node" 2>/dev/null; wait "$node" 2>/dev/null || true' EXIT
"$S/scorecard" my_pi --external --out docs/scorecard/my_pi

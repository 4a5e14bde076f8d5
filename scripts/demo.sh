#!/usr/bin/env bash
# The main job from a fresh clone: set-up, then the paper's Fig. 11 scenario (SMC-III vs the
# baseline, WOB step 30 -> 40 kN at 150 s) through the ROS graph in lockstep, recorded to
# bags/, and the comparison report (out/demo/comparison.png).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
BIN=ros2_ws/install/drill_bringup/lib/drill_bringup
TOOLS=ros2_ws/install/drill_tools/lib/drill_tools
stamp=$(date +%Y%m%d_%H%M%S)
for sc in fig11_smc3 fig11_baseline; do
  "$BIN/scenario" "$sc" --mode lockstep --bag "bags/demo_${stamp}/$sc"
done
"$TOOLS/report" "bags/demo_${stamp}/fig11_smc3" "bags/demo_${stamp}/fig11_baseline" --out out/demo
echo "figure: out/demo/comparison.png   bags: bags/demo_${stamp}/"

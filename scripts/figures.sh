#!/usr/bin/env bash
# Regenerates every figure and table in docs/ (offline and through the ROS graph).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
B=ros2_ws/install
$B/drill_plant/lib/drill_plant/open_loop --out docs/figures/fig2_open_loop.png
$B/drill_plant/lib/drill_plant/bifurcation --out docs/figures/fig4_bifurcation.png
$B/drill_studies/lib/drill_studies/strings_doc --out docs
$B/drill_studies/lib/drill_studies/paper --mode both --out docs
mkdir -p docs/figures/demo && cp out/demo/comparison.png docs/figures/demo/ 2>/dev/null || true

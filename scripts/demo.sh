#!/usr/bin/env bash
# The main job from a fresh clone: set-up, then the paper's headline scenario.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
ros2_ws/install/drill_plant/lib/drill_plant/open_loop --out out/fig2_open_loop.png

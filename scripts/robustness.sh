#!/usr/bin/env bash
# The robustness atlas study on Dask: writes docs/robustness.md and docs/robustness/ (minutes on 2 cores).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
ros2_ws/install/drill_bringup/lib/drill_bringup/robustness --out docs "$@"

#!/usr/bin/env bash
# Run one of drill_bringup's tools from a fresh clone: set-up first, then the tool with the project's environment.
# usage: scripts/tool.sh <tool> [args...]   (e.g. scripts/tool.sh bench --out docs)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
tool="$1"; shift
exec "ros2_ws/install/drill_bringup/lib/drill_bringup/$tool" "$@"

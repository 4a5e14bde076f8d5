#!/usr/bin/env bash
# Run one of the project's tools from a fresh clone: set-up first, then the tool with the project's environment.
# usage: scripts/tool.sh <tool> [args...]   (e.g. scripts/tool.sh bench --out docs); looked up as ros2 run does
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
tool="$1"; shift
for pkg in drill_bringup drill_tools drill_studies drill_plant drill_controller; do
  exe="ros2_ws/install/$pkg/lib/$pkg/$tool"
  if [ -x "$exe" ]; then exec "$exe" "$@"; fi
done
echo "tool.sh: no tool $tool in drill_bringup, drill_tools, drill_studies, drill_plant or drill_controller" >&2
exit 2

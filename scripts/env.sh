# Source me: environment for every process of this project (bash).
# DDS hygiene: discovery never leaves loopback; a domain of our own.
_DRILL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="${DRILL_VENV:-$_DRILL_ROOT/.venv}"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export MPLBACKEND=Agg
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
_drill_u=$-; set +u
# shellcheck disable=SC1091
. "$_DRILL_ROOT/ros2_ws/install/setup.bash"
# `ros2 run` where there is no ros2cli (the pip-installed ROS 2 has none); a real one stays first
if ! command -v ros2 >/dev/null 2>&1; then export PATH="$_DRILL_ROOT/scripts/bin:$PATH"; fi
case $_drill_u in *u*) set -u;; esac
unset _drill_u

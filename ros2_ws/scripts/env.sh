# Source this file: sets up (first run) and activates the project's environment.
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID unless the caller set them,
#   ROS_LOG_DIR under ros2_ws/log, AMENT_PREFIX_PATH for ament_index_python.
QUAD_REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
export QUAD_REPO
bash "$QUAD_REPO/ros2_ws/scripts/setup_venv.sh" || return 1 2>/dev/null || exit 1
QUAD_VENV="${QUAD_VENV:-$QUAD_REPO/.venv}"
export QUAD_VENV
export VIRTUAL_ENV="$QUAD_VENV"
export PATH="$QUAD_VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$QUAD_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# A domain per user session unless set: derived from the shell's PID, in the safe range 1..100.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$QUAD_REPO/ros2_ws/log/ros}"
export PYTHONUNBUFFERED=1
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$QUAD_VENV/numba_cache}"
mkdir -p "$ROS_LOG_DIR"

#!/usr/bin/env bash
# Fly the default mission: starts the whole graph (one process per node), records the flight to
# a bag under ros2_ws/bags/, then writes the metrics and the plots next to it.
# Usage: ros2_ws/scripts/fly.sh [--scenario FILE] [--graph FILE] [--composed]
#                              [--set NODE.PARAM=VALUE ...] [--startup-timeout S]
# (installs the environment on first use; Ctrl-C stops every process it started)
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
cd "$QUAD_REPO"
exec python -m quad_msgs_tools.fly "$@"

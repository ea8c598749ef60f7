#!/usr/bin/env bash
# Start the node graph of a graph file (default ros2_ws/config/graph.yaml): one process per node
# (or --composed), logs per node and the bag in the run folder; Ctrl-C stops every process it
# started. Exit 0 when the driver (the scenario player) succeeded and no node died.
# Usage: ros2_ws/scripts/run_graph.sh [--graph FILE] [--run-dir DIR] [--composed]
#                                     [--set NODE.PARAM=VALUE ...] [--timeout S]
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
cd "$QUAD_REPO"
exec python -m quad_msgs_tools.graph "$@"

#!/usr/bin/env bash
# The test suite: unit tests of every core, node tests over real DDS processes, system tests.
# Usage: ros2_ws/scripts/run_tests.sh [pytest args]   (installs the environment on first use)
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
cd "$QUAD_REPO"
exec python -m pytest tests "$@"

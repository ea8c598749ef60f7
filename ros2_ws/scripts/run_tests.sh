#!/usr/bin/env bash
# The test suite: unit tests of every core, node tests over real DDS processes, system tests.
# Usage: ros2_ws/scripts/run_tests.sh [pytest args]   (installs the environment on first use)
#
# The whole suite runs in two lanes at once, each its own pytest session (its own ROS domain):
#   graph lane  tests/node tests/system tests/fault  in the foreground, at normal priority: real
#               processes on sim time, bounded by the graph's speed, not by the CPU alone;
#   core lane   everything else (tests/unit, tests/mutation, tests/test_*.py: no DDS) in the
#               background under the SCHED_IDLE policy (chrt --idle; nice 19 where chrt is
#               missing): it takes only the CPU the graph leaves idle and yields it at once
#               when a node wakes up (the graph tests are built to pass on a machine kept busy
#               by two CPU burners, tests/conftest.py cpu_burners). When the graph lane ends,
#               the core lane is put back to the normal policy (a machine that stays busy
#               would otherwise starve it).
# The core lane's report is printed after the graph lane's; the exit code is non-zero if
# either lane failed. Naming tests (a path under tests/, a node id, -k, -m, --lf) runs one plain
# pytest session on what is named, as `python -m pytest tests ARGS` did. QUAD_TEST_LANES=0 runs
# the whole suite in one session.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
cd "$QUAD_REPO"

single=0
if [ "${QUAD_TEST_LANES:-1}" = "0" ]; then single=1; fi
for a in "$@"; do
  case "$a" in
    tests|tests/*|*::*|-k|-k*|-m|-m*|--lf|--last-failed|--deselect*|--co|--collect-only)
      single=1 ;;
  esac
done
if [ "$single" = "1" ]; then
  if printf '%s\n' "$@" | grep -qE '^(tests|tests/.*|.*::.*)$'; then
    exec python -m pytest "$@"
  fi
  exec python -m pytest tests "$@"
fi

# per-lane --basetemp (two sessions must not share one folder)
graph_args=() core_args=()
for a in "$@"; do
  case "$a" in
    --basetemp=*) graph_args+=("${a}/graph"); core_args+=("${a}/core") ;;
    *) graph_args+=("$a"); core_args+=("$a") ;;
  esac
done
mapfile -t core_paths < <(cd "$QUAD_REPO" && ls -d tests/unit tests/mutation tests/test_*.py \
                            2>/dev/null)
core_log="$(mktemp -t quad-core-lane.XXXXXX.log)"
idle=(nice -n 19)
if command -v chrt > /dev/null && chrt --idle 0 true 2> /dev/null; then idle=(chrt --idle 0); fi
echo "[tests] core lane (${core_paths[*]}) in the background (${idle[*]}): $core_log"
"${idle[@]}" python -m pytest "${core_paths[@]}" "${core_args[@]}" > "$core_log" 2>&1 &
core_pid=$!
# the core lane is ours: stopped with this script (Ctrl-C, a CI time-out), by its PID (SIGTERM:
# a background job of a script ignores SIGINT)
trap 'kill -TERM "$core_pid" 2>/dev/null || true; wait "$core_pid" 2>/dev/null || true' \
  INT TERM
graph_rc=0
echo "[tests] graph lane: tests/node tests/system tests/fault"
python -m pytest tests/node tests/system tests/fault "${graph_args[@]}" || graph_rc=$?
# the graph lane is done: the core lane gets a normal share of the CPU again (on a machine that
# stays busy it would otherwise wait for idle CPU that never comes); its later children inherit
if kill -0 "$core_pid" 2> /dev/null; then
  chrt --all-tasks --other -p 0 "$core_pid" > /dev/null 2>&1 || true
  renice -n 0 -p "$core_pid" > /dev/null 2>&1 || true
fi
core_rc=0
wait "$core_pid" || core_rc=$?
trap - INT TERM
echo
echo "[tests] core lane report (tests/unit, tests/mutation, tests/test_*.py):"
cat "$core_log"
rm -f "$core_log"
echo "[tests] graph lane exit $graph_rc, core lane exit $core_rc"
if [ "$graph_rc" -ne 0 ]; then exit "$graph_rc"; fi
exit "$core_rc"

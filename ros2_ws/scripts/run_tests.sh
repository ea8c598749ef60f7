#!/usr/bin/env bash
# The test suite: unit tests of every core, node tests over real DDS processes, system tests.
# Usage: ros2_ws/scripts/run_tests.sh [pytest args]   (installs the environment on first use)
#
# The whole suite runs in three lanes at once, each its own pytest session (its own ROS domain):
#   system lane  tests/system: the README's commands end to end (fly.sh, run_graph.sh, colcon),
#                in the foreground, at normal priority;
#   node lane    tests/node tests/fault: real node processes on sim time, in the background at
#                normal priority. The two graph lanes overlap: both are bounded by the graph's
#                speed and by waits on sim time and DDS discovery, not by the CPU alone, and
#                every graph test is built to pass on a machine kept busy by two CPU burners
#                (tests/conftest.py cpu_burners), which the other lane is no harder than;
#   core lane    everything else (tests/unit, tests/mutation, tests/test_*.py: no DDS) in the
#                background under the SCHED_IDLE policy (chrt --idle; nice 19 where chrt is
#                missing): it takes only the CPU the graph leaves idle and yields it at once
#                when a node wakes up. When both graph lanes have ended, the core lane is put
#                back to the normal policy (a machine that stays busy would otherwise starve it).
# The node and core lanes' reports are printed after the system lane's; the exit code is
# non-zero if any lane failed. Naming tests (a path under tests/, a node id, -k, -m, --lf) runs
# one plain pytest session on what is named, as `python -m pytest tests ARGS` did.
# QUAD_TEST_LANES=0 runs the whole suite in one session.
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

# per-lane --basetemp (sessions must not share one folder)
system_args=() node_args=() core_args=()
for a in "$@"; do
  case "$a" in
    --basetemp=*) system_args+=("${a}/system"); node_args+=("${a}/node")
                  core_args+=("${a}/core") ;;
    *) system_args+=("$a"); node_args+=("$a"); core_args+=("$a") ;;
  esac
done
mapfile -t core_paths < <(cd "$QUAD_REPO" && ls -d tests/unit tests/mutation tests/test_*.py \
                            2>/dev/null)
core_log="$(mktemp -t quad-core-lane.XXXXXX.log)"
node_log="$(mktemp -t quad-node-lane.XXXXXX.log)"
idle=(nice -n 19)
if command -v chrt > /dev/null && chrt --idle 0 true 2> /dev/null; then idle=(chrt --idle 0); fi
echo "[tests] core lane (${core_paths[*]}) in the background (${idle[*]}): $core_log"
"${idle[@]}" python -m pytest "${core_paths[@]}" "${core_args[@]}" > "$core_log" 2>&1 &
core_pid=$!
echo "[tests] node lane (tests/node tests/fault) in the background: $node_log"
python -m pytest tests/node tests/fault "${node_args[@]}" > "$node_log" 2>&1 &
node_pid=$!
# the background lanes are ours: stopped with this script (Ctrl-C, a CI time-out), by their
# PIDs (SIGTERM: a background job of a script ignores SIGINT)
trap 'kill -TERM "$core_pid" "$node_pid" 2>/dev/null || true
      wait "$core_pid" "$node_pid" 2>/dev/null || true' INT TERM
system_rc=0
echo "[tests] system lane: tests/system"
python -m pytest tests/system "${system_args[@]}" || system_rc=$?
node_rc=0
wait "$node_pid" || node_rc=$?
# the graph lanes are done: the core lane gets a normal share of the CPU again (on a machine
# that stays busy it would otherwise wait for idle CPU that never comes); its later children
# inherit
if kill -0 "$core_pid" 2> /dev/null; then
  chrt --all-tasks --other -p 0 "$core_pid" > /dev/null 2>&1 || true
  renice -n 0 -p "$core_pid" > /dev/null 2>&1 || true
fi
core_rc=0
wait "$core_pid" || core_rc=$?
trap - INT TERM
echo
echo "[tests] node lane report (tests/node, tests/fault):"
cat "$node_log"
echo
echo "[tests] core lane report (tests/unit, tests/mutation, tests/test_*.py):"
cat "$core_log"
rm -f "$core_log" "$node_log"
echo "[tests] system lane exit $system_rc, node lane exit $node_rc, core lane exit $core_rc"
for rc in "$system_rc" "$node_rc" "$core_rc"; do
  if [ "$rc" -ne 0 ]; then exit "$rc"; fi
done
exit 0

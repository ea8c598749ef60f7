"""Helpers shared by the system tests (not a test module)."""
import os
from pathlib import Path
import re
import signal
import subprocess
import sys

import yaml

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:      # the system tests score flights with experiments/ code
    sys.path.insert(0, str(REPO))


def pids_started(text: str) -> dict[str, int]:
    """The PIDs the graph runner says it started ("started NAME (pid N)")."""
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r'started (\S+) \(pid (\d+)\)', text)}


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f'/proc/{pid}/stat').read_text().split()[2] != 'Z'
    except OSError:
        return False


def start_script(argv, **kw) -> subprocess.Popen:
    """Start a graph script (fly.sh, run_graph.sh) in a process group of its own: the runner's
    nodes are in it too, so :func:`stop_script` can stop everything the script started even
    when the runner itself is gone (a test that fails mid-flight must not leave eight nodes
    flying into the next test on the same ROS domain: seen in CI, the next runner's configure
    requests reached the orphans)."""
    return subprocess.Popen(argv, start_new_session=True, **kw)


def stop_script(proc: subprocess.Popen, grace_s: float = 60.0) -> None:
    """Stop a script started by :func:`start_script`: SIGINT to the runner (it stops its nodes
    and closes the bag), and after ``grace_s`` SIGKILL to its whole process group (by the
    group's id, the runner's PID)."""
    if proc.poll() is None:
        try:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=grace_s)
        except (subprocess.TimeoutExpired, ValueError, OSError):
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)      # whatever of the group is left
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        pass


def run_script(argv, timeout: float, **kw) -> subprocess.CompletedProcess:
    """``subprocess.run(argv, capture_output=True, text=True, timeout=...)`` for a graph script,
    stopping its whole process group on a time-out or an error (:func:`stop_script`)."""
    proc = start_script(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    try:
        out, err = proc.communicate(timeout=timeout)
    except BaseException:
        stop_script(proc)
        raise
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def graph_twin(scenario: Path, flight):
    """The batch twin of a recorded graph flight, flown to the scenario's end: the same
    timetable through MissionRunner (the graph's executive core), each request sent when the
    graph's executive accepted it (experiments.bag_flight.align_to_graph), from the ground."""
    from experiments.bag_flight import align_to_graph
    from quad_msgs_tools.operator.scenario import load_scenario
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.executive import Mode
    from quad_plant.core.params import os4_params
    sc = load_scenario(scenario)
    tt, joy = bm.timetable_from_scenario(sc)
    twin = bm.MissionRunner(os4_params(), align_to_graph(tt, flight.executive_transitions),
                            joystick=joy, initial_position_m=(0.0, 0.0, 0.0),
                            initial_mode=Mode.LANDED)
    twin.run_until(sc.end_s)
    return twin


def short_mission_scenario(folder: Path, goal_leg: bool = True) -> Path:
    """A short timetable: take-off, a goal, a 3-point planned mission, landing (~45 s sim).
    Without ``goal_leg``: take-off, the mission from the take-off hover, landing (~32 s sim; the
    busy-cores flight, where every simulated second costs about three of wall time)."""
    mission = folder / 'mission.yaml'
    mission.write_text(yaml.safe_dump({'waypoints': [[1.5, 0.0, 1.5], [1.5, 1.5, 1.5],
                                                      [0.0, 1.5, 1.5]]}))
    takeoff = {'t': 1.0, 'request': 'takeoff', 'required': True, 'retry_for_s': 5.0}
    if goal_leg:
        entries = [takeoff,
                   {'t': 5.0, 'request': 'goal', 'x': 1.5, 'y': 0.0, 'z': 1.5, 'yaw_deg': 0.0,
                    'required': True},
                   {'t': 16.0, 'request': 'mission', 'file': str(mission), 'required': True,
                    'retry_for_s': 5.0},
                   {'t': 36.0, 'request': 'land', 'required': True}]
    else:
        entries = [takeoff,
                   {'t': 5.0, 'request': 'mission', 'file': str(mission), 'required': True,
                    'retry_for_s': 5.0},
                   {'t': 26.0, 'request': 'land', 'required': True}]
    sc = folder / 'short.yaml'
    sc.write_text(yaml.safe_dump({'name': 'short', 'end_after_s': 6.0, 'entries': entries}))
    return sc

"""Helpers shared by the system tests (not a test module)."""
import os
from pathlib import Path
import re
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


def short_mission_scenario(folder: Path) -> Path:
    """A short timetable: take-off, a goal, a 3-point planned mission, landing (~45 s sim)."""
    mission = folder / 'mission.yaml'
    mission.write_text(yaml.safe_dump({'waypoints': [[1.5, 0.0, 1.5], [1.5, 1.5, 1.5],
                                                      [0.0, 1.5, 1.5]]}))
    sc = folder / 'short.yaml'
    sc.write_text(yaml.safe_dump({
        'name': 'short', 'end_after_s': 6.0, 'entries': [
            {'t': 1.0, 'request': 'takeoff', 'required': True, 'retry_for_s': 5.0},
            {'t': 5.0, 'request': 'goal', 'x': 1.5, 'y': 0.0, 'z': 1.5, 'yaw_deg': 0.0,
             'required': True},
            {'t': 16.0, 'request': 'mission', 'file': str(mission), 'required': True,
             'retry_for_s': 5.0},
            {'t': 36.0, 'request': 'land', 'required': True}]}))
    return sc

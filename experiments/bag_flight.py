"""A recorded node-graph flight in the shape the experiments' metrics read.

The section 9 checks of the experiments (e.g. :func:`experiments.e1_timetable.run`) read a
MissionRunner: ``m.runner.log()`` (a BatchLog: time, state, Euler angles, position reference,
height-automaton state) and ``m.log()`` (layer-4 events: the flip's SPIN start, levelling,
control activation). :class:`BagFlight` gives the same view of a bag recorded by the node graph
(quad_msgs_tools.bag.load.load_flight), so the same checks score the graph and the batch
twin: one law, two harnesses.

Times are shifted by ``t_offset_s`` (a scenario's set-up phase: Table 1's legs start 20 s after
the player) and the data before the shifted zero is dropped. Samples are the odom messages
(100 Hz); the references and automaton states are held (zero-order) at those instants.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, List, Tuple

import numpy as np

from quad_control.core.batch import BatchLog

HEIGHT_CODES = {'IDLE': 0, 'CHANGE': 1, 'SETTLE': 2, 'HOVER': 3}


def _zoh_strings(t: np.ndarray, events: List[Tuple[float, Any]], default: Any) -> list:
    """The value of a (t, value) event list held at each instant of ``t``."""
    out = []
    k = -1
    for ti in t:
        while k + 1 < len(events) and events[k + 1][0] <= ti + 1e-9:
            k += 1
        out.append(events[k][1] if k >= 0 else default)
    return out


@dataclass
class _Log:
    """The BatchLog fields the metrics use."""

    t_s: np.ndarray
    state: np.ndarray
    euler_rad: np.ndarray
    position_ref: np.ndarray
    height_state: np.ndarray

    # the BatchLog views of the state: one definition (quad_control.core.batch)
    position_m = BatchLog.position_m
    velocity_m_s = BatchLog.velocity_m_s


@dataclass
class _Layer4:
    events: list


class _Runner:
    def __init__(self, log: _Log) -> None:
        self._log = log

    def log(self) -> _Log:
        return self._log


class BagFlight:
    """A bag as the experiments' MissionRunner view (see the module docstring).

    Args:
        bag: the bag folder (or a Flight already loaded).
        t_offset_s: sim time of the experiment's t = 0 [s] (sim time since the scenario
            player started, plus its first clock).
    """

    def __init__(self, bag: Any, t_offset_s: float = 0.0) -> None:
        from quad_msgs_tools.bag.load import Flight, load_flight
        from quad_plant.core.state import N_STATE
        fl = bag if isinstance(bag, Flight) else load_flight(Path(bag))
        self.flight = fl
        t0_sim = fl.start_ns * 1e-9
        t = fl.odom.t + t0_sim - t_offset_s            # experiment time
        keep = t >= -1e-9
        t = t[keep]
        st = np.zeros((t.size, N_STATE))
        st[:, 0:3] = fl.odom['pos'][keep]
        st[:, 3:6] = fl.odom['vel_w'][keep]
        st[:, 6:10] = fl.odom['quat'][keep]
        st[:, 10:13] = fl.odom['omega_b'][keep]
        pr_t = fl.position_ref.t + t0_sim - t_offset_s
        ref = np.column_stack([fl.position_ref['pos'], fl.position_ref['yaw']]) \
            if len(fl.position_ref) else np.zeros((0, 4))
        idx = np.searchsorted(pr_t, t, side='right') - 1
        pos_ref = np.full((t.size, 4), np.nan)
        valid = idx >= 0
        pos_ref[valid] = ref[idx[valid]]
        def strings(topic: str) -> List[Tuple[float, str]]:
            return [(ti + t0_sim - t_offset_s, v) for ti, v in fl.strings.get(topic, [])]

        hs = _zoh_strings(t, strings('height/state'), 'IDLE')
        en = [(ti + t0_sim - t_offset_s, v) for ti, v in fl.bools.get('height/enable', [])]
        on = _zoh_strings(t, en, False)
        codes = np.array([HEIGHT_CODES.get(h, 0) if o else -1 for h, o in zip(hs, on)])
        self.runner = _Runner(_Log(t, st, fl.odom['rpy'][keep], pos_ref, codes))
        events = []
        for ti, v in strings('looping/state'):
            if v == 'SPIN':
                events.append((ti, 'looping', 'SPIN_STARTED', True, v))
            elif v in ('DONE', 'RECOVERED'):
                events.append((ti, 'looping', 'LEVELED', True, v))
            events.append((ti, 'looping', 'STATE', True, v))
        self._layer4 = _Layer4(events)
        self.mode_labels = strings('mode')
        self.t_offset_s = float(t_offset_s)
        self.request_times_s = None

    def accepted_times(self, events) -> List[float]:
        """Experiment times at which the graph's executive accepted these events, in order
        (the first matching transitions from the experiment's t = 0 on; e.g. ['GOAL', 'FLIP'])."""
        out = []
        trans = [(t - self.t_offset_s, text) for t, text in self.flight.executive_transitions]
        k = 0
        for ev in events:
            while k < len(trans) and not (trans[k][0] >= -0.5 and
                                          f' on {ev} ' in trans[k][1] + ' '):
                k += 1
            if k == len(trans):
                raise ValueError(f'no accepted {ev} in the recorded flight')
            out.append(trans[k][0])
            k += 1
        return out

    def log(self) -> _Layer4:
        return self._layer4


#: the executive event an operator request of the twin's timetable becomes
REQUEST_EVENTS = {'goal': 'GOAL', 'takeoff': 'TAKEOFF', 'land': 'LAND', 'flip': 'FLIP',
                  'failsafe': 'FAILSAFE', 'mission': 'MISSION_EXECUTE',
                  'set_position': 'SET_POSITION', 'set_fly_by_wire': 'SET_FLY_BY_WIRE'}


def align_to_graph(entries: list, transitions: List[Tuple[float, str]]) -> list:
    """The twin's timetable with each request at the sim time the graph's executive accepted it.

    The scenario player sends its requests at sim times that a loaded machine delays (its
    50 Hz tick, the service round trip); the executive stamps every transition with its own
    sim time (on /diagnostics, in the bag). The i-th request of a kind is matched to the i-th
    accepted transition of its event; a request the graph never accepted keeps its time.

    Args:
        entries: TimetableEntry list (quad_navigation.core.batch_mission).
        transitions: Flight.executive_transitions.
    """
    import copy
    by_event: dict = {}
    for t, text in transitions:
        ev = text.split(' on ', 1)[1].split(' ', 1)[0] if ' on ' in text else ''
        by_event.setdefault(ev, []).append(t)
    used: dict = {}
    out = []
    for e in sorted(entries, key=lambda x: x.t_s):
        ev = REQUEST_EVENTS.get(e.kind, '')
        k = used.get(ev, 0)
        times = by_event.get(ev, [])
        e2 = copy.deepcopy(e)
        if k < len(times):
            e2.t_s = times[k]
            used[ev] = k + 1
        out.append(e2)
    return out

"""Liveness supervision and the fault table, ROS-free (the executive node and the batch twin).

Every flight node's output stream is watched while the node is expected to produce it (its
layer is enabled in the current mode): the plant's (or the estimator's) ``odom``, the angle
layer's ``motor_cmd``, the height layer's ``thrust_cmd``, the position layer's and the
navigation layer's ``attitude_cmd``, the looping node's ``motor_cmd`` during the open-loop part
of a flip. A stream is *lost* when no sample came for ``timeout_sim_s`` of sim time *and* at
least ``lag_wall_s`` of wall time (a node on a loaded machine answering a few frames late is
not dead: at a real-time factor of 3, 80 ms of sim time are 27 ms of wall time), or for
``timeout_wall_s`` of wall time while sim time still advanced by at least ``min_sim_s`` (a dead
angle layer slows a lockstepped plant, so sim time alone would take too long; a whole graph
stalled by the machine's load advances neither clock, so it is not taken for a dead node).
:data:`FAULT_TABLE` gives, for every supervised node and every mode, the response: declarative
like the transition table and tested without DDS. :class:`StreamMonitor` tracks the streams.

Pure Python; never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Dict, List, Optional, Tuple

from .executive import Mode

__all__ = ['Supervised', 'Response', 'FAULT_TABLE', 'fault_response', 'StreamLimits',
           'STREAM_LIMITS', 'StreamMonitor', 'expected_streams']


class Supervised(str, enum.Enum):
    """The nodes the executive supervises (by their output streams)."""

    PLANT = 'plant'            # odom (the plant, or the state estimator in front of it)
    ANGLE = 'angle'            # motor_cmd
    HEIGHT = 'height'          # thrust_cmd
    POSITION = 'position'      # attitude_cmd in POSITION
    NAVIGATION = 'navigation'  # attitude_cmd in FLY_BY_WIRE / TRAJECTORY
    LOOPING = 'looping'        # motor_cmd in the open-loop states of a flip
    ESTIMATOR = 'estimator'    # estimator/state (the state estimator's health, not a stream):
    #                            STALE (no position fix) or DIVERGED; its odom is PLANT's


class Response(str, enum.Enum):
    """What the executive does when a node is lost (docs/executive.md, the fault table)."""

    REPORT = 'report'                  # not in use in this mode: report, keep it out of use
    HOLD_POSITION = 'hold_position'    # POSITION:HOLD at the current pose (position layer on)
    LEVEL_HOLD = 'level_hold'          # the executive brakes and levels, the height layer holds
    #                                    altitude (<MODE>:DEGRADED); lands after a time-out
    DESCENT_COLLECTIVE = 'descent_collective'  # the executive's collective from the vehicle
    #                                    model, a controlled descent to the ground
    STANDBY = 'standby'                # the standby angle layer takes over; without it, FAILSAFE
    STALE_STATE = 'stale_state'        # no vehicle state: FAILSAFE, last resort
    ABORT_FLIP = 'abort_flip'          # FAILSAFE, the angle layer levels first


def _table() -> Dict[Tuple[Supervised, Mode], Response]:
    s, m, r = Supervised, Mode, Response
    airborne = (m.TAKE_OFF, m.POSITION, m.FLY_BY_WIRE, m.TRAJECTORY, m.LOOPING, m.LANDING,
                m.FAILSAFE)
    t: Dict[Tuple[Supervised, Mode], Response] = {}
    for node in s:
        t[(node, m.LANDED)] = r.REPORT          # on the ground nothing flies: report only
    for mode in airborne:
        t[(s.PLANT, mode)] = r.STALE_STATE
        t[(s.ANGLE, mode)] = r.STANDBY
        t[(s.HEIGHT, mode)] = r.DESCENT_COLLECTIVE
        t[(s.LOOPING, mode)] = r.REPORT
    t[(s.HEIGHT, m.LOOPING)] = r.DESCENT_COLLECTIVE
    t[(s.LOOPING, m.LOOPING)] = r.ABORT_FLIP
    for mode in (m.TAKE_OFF, m.POSITION, m.LANDING):
        t[(s.POSITION, mode)] = r.LEVEL_HOLD
        t[(s.NAVIGATION, mode)] = r.REPORT
    for mode in (m.FLY_BY_WIRE, m.TRAJECTORY):
        t[(s.POSITION, mode)] = r.REPORT
        t[(s.NAVIGATION, mode)] = r.HOLD_POSITION
    for mode in (m.LOOPING, m.FAILSAFE):
        t[(s.POSITION, mode)] = r.REPORT
        t[(s.NAVIGATION, mode)] = r.REPORT
    # the estimate of the position drifts (the IMU still holds the attitude, the barometer the
    # height): the position and navigation layers are switched off, the executive brakes level
    for mode in (m.TAKE_OFF, m.POSITION, m.LANDING, m.FLY_BY_WIRE, m.TRAJECTORY):
        t[(s.ESTIMATOR, mode)] = r.LEVEL_HOLD
    for mode in (m.LOOPING, m.FAILSAFE):   # the flip is open loop; FAILSAFE needs no position
        t[(s.ESTIMATOR, mode)] = r.REPORT
    return t


#: (lost node, mode) -> response, for every supervised node and every mode.
FAULT_TABLE: Dict[Tuple[Supervised, Mode], Response] = _table()


def fault_response(node: Supervised, mode: Mode) -> Response:
    """The response of the fault table."""
    return FAULT_TABLE[(Supervised(node), mode)]


@dataclass(frozen=True)
class StreamLimits:
    """When a stream counts as lost (see the module docstring) [s]."""

    timeout_sim_s: float
    lag_wall_s: float
    timeout_wall_s: float
    min_sim_s: float


#: Per stream. The 100 Hz streams (odom, thrust_cmd, attitude_cmd; QoS deadline 50 ms): lost
#: after 60 ms of sim time (six samples, and 50 ms of wall time). The outer layers' wall rule
#: needs those 60 ms of sim as well (it adds nothing to the sim rule, on purpose): the plant
#: is lockstepped on the angle layer only, so a dead outer layer does not slow sim time, and a
#: loaded machine that starves an outer layer for 180 ms of wall time while the plant advances
#: 20 ms (two samples) is not a lost layer (a burner run of the suite declared height and
#: position lost that way mid-flight). The plant's odom keeps 180 ms of wall with >= 20 ms of
#: sim (its own loss is also said on wall time when sim time stops, node supervisor).
#: motor_cmd (500 Hz: the angle layer, the looping node in a flip; deadline
#: 10 ms): after 50 ms of sim (and 50 ms wall), or 180 ms of wall with >= 6 ms of sim (a dead
#: angle layer slows the lockstepped plant to one 2 ms frame per 20 ms of wall time). Checked
#: every 10 ms of wall time and on every executive tick, a loss is found within 100 ms of sim
#: time (the limit, the last sample's period, the check's) and 200 ms of wall time at real time
#: (at a real-time factor of 3 the 50 ms wall lag rules: 150 ms of sim). The hot-standby angle
#: layer takes command after 20 ms (sim) or 30 ms (wall) without the primary's commands
#: (quad_control/angle_node.py), before the executive would call the angle layer lost.
STREAM_LIMITS: Dict[Supervised, StreamLimits] = {
    Supervised.PLANT: StreamLimits(0.06, 0.05, 0.18, 0.02),
    Supervised.ANGLE: StreamLimits(0.05, 0.05, 0.18, 0.006),
    Supervised.HEIGHT: StreamLimits(0.06, 0.05, 0.18, 0.06),
    Supervised.POSITION: StreamLimits(0.06, 0.05, 0.18, 0.06),
    Supervised.NAVIGATION: StreamLimits(0.06, 0.05, 0.18, 0.06),
    Supervised.LOOPING: StreamLimits(0.05, 0.05, 0.18, 0.006),
}


def expected_streams(enables: Dict[str, bool], mode_label: str) -> Dict[Supervised, bool]:
    """Which streams must flow now: the plant always; a layer while it is enabled (navigation
    only in FLY_BY_WIRE / TRAJECTORY, where it commands); the looping node in its open-loop
    states (angle enabled means the angle layer commands the motors)."""
    mode = mode_label.split(':', 1)[0]
    sub = mode_label.split(':', 1)[1] if ':' in mode_label else ''
    open_loop = mode == 'LOOPING' and sub in ('LIFT_OFF', 'SPIN', 'SPINNING', 'COUNTER_SPIN')
    return {
        Supervised.PLANT: True,
        Supervised.ANGLE: bool(enables.get('angle')),
        Supervised.HEIGHT: bool(enables.get('height')),
        Supervised.POSITION: bool(enables.get('position')),
        Supervised.NAVIGATION: bool(enables.get('navigation'))
        and mode in ('FLY_BY_WIRE', 'TRAJECTORY'),
        Supervised.LOOPING: open_loop,
    }


@dataclass
class _Stream:
    expected: bool = False
    since_sim: float = math.nan       # when it became expected (sim)
    since_wall: float = math.nan
    last_sim: float = math.nan        # last sample (sim, wall)
    last_wall: float = math.nan
    lost: bool = False
    lost_at_sim: float = math.nan
    samples: int = 0


class StreamMonitor:
    """Tracks the supervised streams; reports the ones that are lost and come back.

    Feed samples with :meth:`sample`, tell it what is expected with :meth:`expect`, and call
    :meth:`check` on every clock advance (and from a wall-clock timer): it returns the streams
    that have just been lost. A lost stream whose samples resume is reported by :meth:`sample`
    returning True (it is back).
    """

    def __init__(self, limits: Optional[Dict[Supervised, StreamLimits]] = None) -> None:
        self.limits = dict(STREAM_LIMITS if limits is None else limits)
        self.streams: Dict[Supervised, _Stream] = {n: _Stream() for n in Supervised}

    def expect(self, expected: Dict[Supervised, bool], t_sim: float, t_wall: float) -> None:
        """Start (or stop) expecting streams; a stream newly expected gets its full time-out
        from now (a layer just enabled needs a tick to answer)."""
        for node, on in expected.items():
            st = self.streams[node]
            if on and not st.expected:
                st.since_sim, st.since_wall = t_sim, t_wall
            if not on:
                st.lost = False        # not expected: never lost (its loss was handled)
            st.expected = bool(on)

    def sample(self, node: Supervised, t_sim: float, t_wall: float) -> bool:
        """A sample of ``node``'s stream at (t_sim, t_wall); True when the stream was lost and
        is back."""
        st = self.streams[Supervised(node)]
        st.last_sim, st.last_wall = t_sim, t_wall
        st.samples += 1
        if st.lost:
            st.lost = False
            return True
        return False

    def check(self, t_sim: float, t_wall: float) -> List[Tuple[Supervised, str]]:
        """The streams lost by now, each once: (node, why)."""
        out = []
        for node, st in self.streams.items():
            if not st.expected or st.lost:
                continue
            lim = self.limits[node]
            ref_sim = st.last_sim if not math.isnan(st.last_sim) and \
                (math.isnan(st.since_sim) or st.last_sim >= st.since_sim) else st.since_sim
            ref_wall = st.last_wall if not math.isnan(st.last_wall) and \
                (math.isnan(st.since_wall) or st.last_wall >= st.since_wall) else st.since_wall
            if math.isnan(ref_sim):
                continue
            gap_sim = t_sim - ref_sim
            gap_wall = t_wall - ref_wall if not math.isnan(ref_wall) else 0.0
            why = ''
            if gap_sim > lim.timeout_sim_s and gap_wall >= lim.lag_wall_s:
                why = (f'no sample for {gap_sim * 1e3:.0f} ms of sim time '
                       f'({gap_wall * 1e3:.0f} ms of wall time)')
            elif gap_wall > lim.timeout_wall_s and gap_sim >= lim.min_sim_s:
                why = (f'no sample for {gap_wall * 1e3:.0f} ms of wall time '
                       f'({gap_sim * 1e3:.0f} ms of sim time)')
            if why:
                st.lost = True
                st.lost_at_sim = t_sim
                out.append((node, why))
        return out

    def lost(self) -> List[Supervised]:
        return [n for n, st in self.streams.items() if st.lost]


#: What each response does, in words (docs/executive.md carries this table, checked by a test).
RESPONSE_TEXT = {
    Response.REPORT: 'report (not in use in this mode)',
    Response.HOLD_POSITION: 'brake level at once; confirmed: POSITION hold here',
    Response.LEVEL_HOLD: 'brake level at once (DEGRADED), height held; confirmed: hold here, '
                         'land after 10 s',
    Response.DESCENT_COLLECTIVE: 'executive collective holds the altitude; confirmed: '
                                 'controlled descent, LANDED',
    Response.STANDBY: 'the standby commands (no loss seen); without one, confirmed: FAILSAFE',
    Response.STALE_STATE: 'report; confirmed (or odom stale): FAILSAFE',
    Response.ABORT_FLIP: 'FAILSAFE at once, the angle layer levels first',
}


def fault_table_markdown() -> str:
    """FAULT_TABLE as a markdown table: a row per supervised node, a column per mode."""
    modes = list(Mode)
    lines = ['| lost \\ mode | ' + ' | '.join(m.value for m in modes) + ' |',
             '|---|' + '---|' * len(modes)]
    for node in Supervised:
        lines.append(f'| {node.value} | ' + ' | '.join(
            FAULT_TABLE[(node, m)].value for m in modes) + ' |')
    lines.append('')
    lines.append('| response | what the executive does |')
    lines.append('|---|---|')
    for r in Response:
        lines.append(f'| {r.value} | {RESPONSE_TEXT[r]} |')
    return '\n'.join(lines)

"""Hybrid executive: a Moore automaton as a declarative transition table (STYLE habits 7-8),
and the position-control sequencer of MODEL_SPEC section 6.8 (paper Fig. 6).

The executive's output is a function of its mode only (Moore): layer_enables(mode) tells the
wrapper which `<layer>/enable` topics to set. Transitions are rows
(name, from, event, guard, to, action); process(event, **ctx) evaluates the first row whose
(from, event) matches, runs its guard on ctx and either switches the mode or refuses with a
reason, keeping the mode. FAILSAFE is reachable from every mode. The core only records the
transitions; the node wrapper logs them (INFO), logs refusals (WARN) and publishes `mode`.

Pure Python/numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from quad_msgs_tools.core.layers import LAYERS
from quad_plant.core.rotation import wrap_angle

__all__ = [
    'Mode',
    'Event',
    'Action',
    'Transition',
    'TransitionResult',
    'TRANSITIONS',
    'LAYERS',
    'AIRBORNE_MODES',
    'Executive',
    'layer_enables',
    'mode_label',
    'SeqState',
    'PositionRequest',
    'SequencerThresholds',
    'SequencerOutput',
    'PositionSequencer',
]


class Mode(enum.Enum):
    """Executive modes (published on `mode`)."""

    LANDED = 'LANDED'
    TAKE_OFF = 'TAKE_OFF'
    POSITION = 'POSITION'
    FLY_BY_WIRE = 'FLY_BY_WIRE'
    TRAJECTORY = 'TRAJECTORY'
    LOOPING = 'LOOPING'
    LANDING = 'LANDING'
    FAILSAFE = 'FAILSAFE'


class Event(enum.Enum):
    """Operator requests and completion / health events."""

    TAKEOFF = 'TAKEOFF'
    TAKEOFF_DONE = 'TAKEOFF_DONE'
    GOAL = 'GOAL'
    JOY_ACTIVE = 'JOY_ACTIVE'
    SET_POSITION = 'SET_POSITION'
    SET_FLY_BY_WIRE = 'SET_FLY_BY_WIRE'
    MISSION_EXECUTE = 'MISSION_EXECUTE'
    MISSION_DONE = 'MISSION_DONE'
    FLIP = 'FLIP'
    LOOP_DONE = 'LOOP_DONE'
    LOOP_ABORTED = 'LOOP_ABORTED'
    LAND = 'LAND'
    LANDED = 'LANDED'
    FAILSAFE = 'FAILSAFE'
    STALE_STATE = 'STALE_STATE'


class Action(str, enum.Enum):
    """What a transition does on entry, performed by the ExecutiveController (one place for the
    node graph and the batch twin). The value is the action's name in logs and diagnostics."""

    NONE = 'none'
    CLIMB_TO_TAKEOFF_HEIGHT = 'hold_xy_climb_to_takeoff_height'
    HOLD_CURRENT_POSITION = 'hold_current_position'
    CANCEL_MISSION_HOLD = 'cancel_mission_hold_current_position'
    SEQUENCE_GOAL = 'sequence_goal'
    CANCEL_MISSION_SEQUENCE_GOAL = 'cancel_mission_sequence_goal'
    START_FLY_BY_WIRE = 'start_fly_by_wire'
    CANCEL_MISSION_START_FLY_BY_WIRE = 'cancel_mission_start_fly_by_wire'
    START_MISSION = 'start_mission'
    HOLD_FINAL_WAYPOINT = 'hold_final_waypoint'
    START_FLIP = 'start_flip_store_position'
    RETURN_TO_PREFLIP = 'return_to_preflip_position'
    DESCEND_AT_CURRENT_XY = 'descend_at_current_xy'
    LEVEL_DESCENT = 'level_descent'
    MOTORS_OFF = 'motors_off'


#: LAYERS (quad_msgs_tools.core.layers): the layer names of layer_enables

#: Modes in which the vehicle is (or may be) in the air.
AIRBORNE_MODES = (Mode.TAKE_OFF, Mode.POSITION, Mode.FLY_BY_WIRE, Mode.TRAJECTORY,
                  Mode.LOOPING, Mode.LANDING, Mode.FAILSAFE)

Guard = Callable[[Mapping[str, object]], Tuple[bool, str]]


def _always(ctx: Mapping[str, object]) -> Tuple[bool, str]:
    return True, ''


def _require(name: str, reason: str) -> Guard:
    def guard(ctx: Mapping[str, object]) -> Tuple[bool, str]:
        if name not in ctx:
            return False, f'guard needs context "{name}"'
        return (True, '') if bool(ctx[name]) else (False, reason)
    guard.__name__ = f'require_{name}'
    return guard


def _all(*guards: Guard) -> Guard:
    def guard(ctx: Mapping[str, object]) -> Tuple[bool, str]:
        for g in guards:
            ok, why = g(ctx)
            if not ok:
                return False, why
        return True, ''
    return guard


_state_fresh = _require('state_fresh', 'vehicle state is stale')
_plan_ready = _require('plan_ready', 'no planned mission (send waypoints first)')
_hovering = _require('hovering', 'not hovering (height automaton not in HOVER)')


def _safe_altitude(ctx: Mapping[str, object]) -> Tuple[bool, str]:
    if 'altitude_m' not in ctx or 'safe_altitude_m' not in ctx:
        return False, 'guard needs context "altitude_m" and "safe_altitude_m"'
    z = float(ctx['altitude_m'])            # type: ignore[arg-type]
    z_min = float(ctx['safe_altitude_m'])   # type: ignore[arg-type]
    if z < z_min:
        return False, f'altitude {z:.2f} m below the safe altitude {z_min:.2f} m'
    return True, ''


@dataclass(frozen=True)
class Transition:
    """One row of the table.

    Attributes:
        name: row name (logged).
        source: mode the row leaves.
        event: triggering event.
        guard: ctx -> (ok, reason); the row is refused with reason when ok is False.
        target: mode entered.
        action: the Action performed on the transition (Action.NONE: nothing).
    """

    name: str
    source: Mode
    event: Event
    guard: Guard
    target: Mode
    action: Action = Action.NONE

    def __post_init__(self) -> None:
        if not isinstance(self.action, Action):   # a row written with the action's name
            object.__setattr__(self, 'action', Action(self.action))


def _rows() -> Tuple[Transition, ...]:
    m, e, a = Mode, Event, Action
    rows: List[Transition] = [
        Transition('takeoff', m.LANDED, e.TAKEOFF, _state_fresh, m.TAKE_OFF,
                   a.CLIMB_TO_TAKEOFF_HEIGHT),
        Transition('takeoff_done', m.TAKE_OFF, e.TAKEOFF_DONE, _always, m.POSITION,
                   a.HOLD_CURRENT_POSITION),
        Transition('goal', m.POSITION, e.GOAL, _always, m.POSITION, a.SEQUENCE_GOAL),
        Transition('goal_from_fly_by_wire', m.FLY_BY_WIRE, e.GOAL, _always, m.POSITION,
                   a.SEQUENCE_GOAL),
        Transition('goal_cancels_mission', m.TRAJECTORY, e.GOAL, _always, m.POSITION,
                   a.CANCEL_MISSION_SEQUENCE_GOAL),
        Transition('joy_from_position', m.POSITION, e.JOY_ACTIVE, _always, m.FLY_BY_WIRE,
                   a.START_FLY_BY_WIRE),
        Transition('joy_in_fly_by_wire', m.FLY_BY_WIRE, e.JOY_ACTIVE, _always,
                   m.FLY_BY_WIRE, a.NONE),
        Transition('joy_overrides_mission', m.TRAJECTORY, e.JOY_ACTIVE, _always,
                   m.FLY_BY_WIRE, a.CANCEL_MISSION_START_FLY_BY_WIRE),
        Transition('set_fly_by_wire', m.POSITION, e.SET_FLY_BY_WIRE, _always, m.FLY_BY_WIRE,
                   a.START_FLY_BY_WIRE),
        Transition('set_fly_by_wire_from_mission', m.TRAJECTORY, e.SET_FLY_BY_WIRE, _always,
                   m.FLY_BY_WIRE, a.CANCEL_MISSION_START_FLY_BY_WIRE),
        Transition('set_position', m.FLY_BY_WIRE, e.SET_POSITION, _always, m.POSITION,
                   a.HOLD_CURRENT_POSITION),
        Transition('set_position_from_mission', m.TRAJECTORY, e.SET_POSITION, _always,
                   m.POSITION, a.CANCEL_MISSION_HOLD),
        Transition('set_position_in_position', m.POSITION, e.SET_POSITION, _always,
                   m.POSITION, a.HOLD_CURRENT_POSITION),
        Transition('mission_execute', m.POSITION, e.MISSION_EXECUTE,
                   _all(_plan_ready, _hovering), m.TRAJECTORY, a.START_MISSION),
        Transition('mission_done', m.TRAJECTORY, e.MISSION_DONE, _always, m.POSITION,
                   a.HOLD_FINAL_WAYPOINT),
        Transition('flip', m.POSITION, e.FLIP, _all(_hovering, _safe_altitude), m.LOOPING,
                   a.START_FLIP),
        Transition('loop_done', m.LOOPING, e.LOOP_DONE, _always, m.POSITION,
                   a.RETURN_TO_PREFLIP),
        Transition('loop_aborted', m.LOOPING, e.LOOP_ABORTED, _always, m.POSITION,
                   a.RETURN_TO_PREFLIP),
        Transition('landed', m.LANDING, e.LANDED, _always, m.LANDED, a.MOTORS_OFF),
        Transition('failsafe_landed', m.FAILSAFE, e.LANDED, _always, m.LANDED, a.MOTORS_OFF),
    ]
    for src in (m.TAKE_OFF, m.POSITION, m.FLY_BY_WIRE, m.TRAJECTORY):
        rows.append(Transition(f'land_from_{src.value.lower()}', src, e.LAND, _always,
                               m.LANDING, a.DESCEND_AT_CURRENT_XY))
    for src in Mode:
        rows.append(Transition(f'failsafe_from_{src.value.lower()}', src, e.FAILSAFE, _always,
                               m.FAILSAFE, a.LEVEL_DESCENT))
        if src is not m.LANDED:
            rows.append(Transition(f'stale_state_in_{src.value.lower()}', src, e.STALE_STATE,
                                   _always, m.FAILSAFE, a.LEVEL_DESCENT))
    return tuple(rows)


#: The transition table (read-only).
TRANSITIONS: Tuple[Transition, ...] = _rows()

_LAYER_TABLE: Dict[Mode, Tuple[bool, bool, bool, bool, bool]] = {
    #                     angle  height position navigation looping
    Mode.LANDED:         (False, False, False, False, False),
    Mode.TAKE_OFF:       (True, True, True, False, False),
    Mode.POSITION:       (True, True, True, False, False),
    Mode.FLY_BY_WIRE:    (True, True, False, True, False),
    Mode.TRAJECTORY:     (True, True, False, True, False),
    Mode.LOOPING:        (False, False, False, False, True),
    Mode.LANDING:        (True, True, True, False, False),
    Mode.FAILSAFE:       (True, True, False, False, False),
}


def layer_enables(mode: Mode, looping_state: Optional[str] = None) -> Dict[str, bool]:
    """Which layers are enabled in a mode (the paper's switching).

    POSITION: angle + height + position. TRAJECTORY: angle + height, the LQT (navigation)
    drives the attitude, position off. FLY_BY_WIRE: angle + height, the navigation velocity
    loop drives the attitude. LOOPING: the looping automaton alone on the motors; during its
    CONTROL_ACTIVATION state (pass looping_state='CONTROL_ACTIVATION') angle + height come back
    on for the level-first recovery, position stays off. FAILSAFE: angle + height (level
    attitude, descending height reference), position and navigation off.

    Returns:
        dict layer name -> enabled, keys LAYERS.
    """
    flags = _LAYER_TABLE[mode]
    out = dict(zip(LAYERS, flags))
    if mode is Mode.LOOPING and looping_state == 'CONTROL_ACTIVATION':
        out['angle'] = True
        out['height'] = True
    return out


def mode_label(mode: Mode, substate: Optional[str] = None) -> str:
    """String published on `mode`, e.g. 'POSITION/XY'."""
    return mode.value if not substate else f'{mode.value}/{substate}'


@dataclass(frozen=True)
class TransitionResult:
    """Outcome of Executive.process.

    Attributes:
        accepted: the transition happened.
        reason: refusal reason ('' when accepted).
        event: the event processed.
        source: mode before.
        target: mode after (== source when refused).
        row: name of the matching row ('' when no row matched).
        action: the row's Action (Action.NONE when refused).
    """

    accepted: bool
    reason: str
    event: Event
    source: Mode
    target: Mode
    row: str = ''
    action: Action = Action.NONE


class Executive:
    """Table-driven hybrid executive.

    Args:
        initial_mode: mode at start (LANDED for a real vehicle; the paper's experiments start
            in the air, i.e. POSITION).
        transitions: the table (default TRANSITIONS).
    """

    def __init__(self, initial_mode: Mode = Mode.LANDED,
                 transitions: Sequence[Transition] = TRANSITIONS) -> None:
        self._mode = initial_mode
        self._table: Dict[Tuple[Mode, Event], Transition] = {}
        for row in transitions:
            key = (row.source, row.event)
            if key in self._table:
                raise ValueError(f'duplicate transition for {key}: {row.name}')
            self._table[key] = row
        self._history: List[TransitionResult] = []

    @property
    def mode(self) -> Mode:
        """Current mode."""
        return self._mode

    @property
    def history(self) -> Tuple[TransitionResult, ...]:
        """Every processed event, accepted or refused, in order."""
        return tuple(self._history)

    def allowed_events(self, mode: Optional[Mode] = None) -> Tuple[Event, ...]:
        """Events that have a row leaving `mode` (default the current mode)."""
        src = self._mode if mode is None else mode
        return tuple(ev for ev in Event if (src, ev) in self._table)

    def layer_enables(self, looping_state: Optional[str] = None) -> Dict[str, bool]:
        """layer_enables() of the current mode."""
        return layer_enables(self._mode, looping_state)

    def process(self, event: Event, **ctx: object) -> TransitionResult:
        """Process one event.

        Args:
            event: the Event.
            **ctx: guard context, e.g. state_fresh, hovering, plan_ready, altitude_m,
                safe_altitude_m.

        Returns:
            TransitionResult; refused events keep the mode.
        """
        src = self._mode
        row = self._table.get((src, event))
        if row is None:
            res = TransitionResult(False, f'{event.value} not allowed in {src.value}',
                                   event, src, src)
        else:
            ok, why = row.guard(ctx)
            if ok:
                self._mode = row.target
                res = TransitionResult(True, '', event, src, row.target, row.name, row.action)
            else:
                res = TransitionResult(False, f'{event.value} refused in {src.value}: {why}',
                                       event, src, src, row.name)
        self._history.append(res)
        return res


# ----------------------------------------------------------------------------------------
# Position-control sequencer (section 6.8, paper Fig. 6)


class SeqState(enum.Enum):
    """Sequencer sub-state (published after the mode, e.g. POSITION/XY)."""

    HEIGHT = 'HEIGHT'
    XY = 'XY'
    YAW = 'YAW'
    DONE = 'DONE'


@dataclass(frozen=True)
class PositionRequest:
    """A position request (world ENU) [m] and yaw [rad]."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float


@dataclass(frozen=True)
class SequencerThresholds:
    """[PROP] thresholds of section 6.8.

    Attributes:
        z_error_m: XY may start when |e_z| < this and the height automaton is in HOVER (0.1).
        xy_error_m: YAW may start when |e_xy| < this (0.3) ...
        xy_speed_m_s: ... and |v_xy| < this (0.3).
        yaw_done_rad: DONE when |e_yaw| < this ([PROP] 2 deg).
        hover_state: the height automaton's HOVER state name.
    """

    z_error_m: float = 0.1
    xy_error_m: float = 0.3
    xy_speed_m_s: float = 0.3
    yaw_done_rad: float = math.radians(2.0)
    hover_state: str = 'HOVER'


@dataclass(frozen=True)
class SequencerOutput:
    """References to apply now.

    Attributes:
        position_ref_m: (x, y, z) [m].
        yaw_ref_rad: [rad].
        substate: SeqState.
        changed: the sub-state changed in this update.
    """

    position_ref_m: Tuple[float, float, float]
    yaw_ref_rad: float
    substate: SeqState
    changed: bool


class PositionSequencer:
    """Splits each request into HEIGHT -> XY -> YAW -> DONE (section 6.8).

    While blocked, x, y and yaw stay at the previously applied references; yaw is held
    constant during XY.

    Args:
        initial_ref: the references applied before the first request (typically the current
            pose when POSITION is entered).
        thresholds: SequencerThresholds.
    """

    def __init__(self, initial_ref: PositionRequest,
                 thresholds: Optional[SequencerThresholds] = None) -> None:
        self.thresholds = thresholds if thresholds is not None else SequencerThresholds()
        self._applied = initial_ref
        self._target = initial_ref
        self._state = SeqState.DONE

    @property
    def substate(self) -> SeqState:
        """Current sub-state."""
        return self._state

    @property
    def target(self) -> PositionRequest:
        """The request being sequenced."""
        return self._target

    def reset(self, ref: PositionRequest) -> None:
        """Hold `ref` immediately (no sequencing), e.g. on entering POSITION from a mission."""
        self._applied = ref
        self._target = ref
        self._state = SeqState.DONE

    def set_request(self, request: PositionRequest) -> None:
        """Start sequencing a new request (from HEIGHT)."""
        self._target = request
        self._applied = PositionRequest(self._applied.x_m, self._applied.y_m, request.z_m,
                                        self._applied.yaw_rad)
        self._state = SeqState.HEIGHT

    def update(self, request: Optional[PositionRequest], position_m, velocity_m_s,
               yaw_rad: float, height_state: str) -> SequencerOutput:
        """One step.

        Args:
            request: a request (a new one restarts the sequence; the same one, or None,
                continues).
            position_m: (3,) measured world position [m].
            velocity_m_s: (2,) or (3,) measured world velocity [m/s].
            yaw_rad: measured yaw [rad].
            height_state: the height automaton's state name (CHANGE / SETTLE / HOVER).

        Returns:
            SequencerOutput.
        """
        th = self.thresholds
        if request is not None and request != self._target:
            self.set_request(request)
        before = self._state
        pos = np.asarray(position_m, dtype=float)
        vel = np.asarray(velocity_m_s, dtype=float)
        tgt = self._target
        if self._state is SeqState.HEIGHT:
            if height_state == th.hover_state and abs(tgt.z_m - pos[2]) < th.z_error_m:
                self._state = SeqState.XY
                self._applied = PositionRequest(tgt.x_m, tgt.y_m, tgt.z_m,
                                                self._applied.yaw_rad)
        elif self._state is SeqState.XY:
            e_xy = math.hypot(tgt.x_m - pos[0], tgt.y_m - pos[1])
            v_xy = math.hypot(vel[0], vel[1])
            if e_xy < th.xy_error_m and v_xy < th.xy_speed_m_s:
                self._state = SeqState.YAW
                self._applied = tgt
        elif self._state is SeqState.YAW:
            if abs(wrap_angle(tgt.yaw_rad - yaw_rad)) < th.yaw_done_rad:
                self._state = SeqState.DONE
        a = self._applied
        return SequencerOutput(position_ref_m=(a.x_m, a.y_m, a.z_m), yaw_ref_rad=a.yaw_rad,
                               substate=self._state, changed=self._state is not before)

"""The executive's behaviour, ROS-free: one implementation for the node graph and the batch twin.

:class:`ExecutiveController` wraps the transition table (:mod:`.executive`) with everything a
mode does: the take-off and landing checks, the position sequencer (z -> xy -> yaw), the
fly-by-wire stick logic, the descent of LANDING / FAILSAFE, the loop watchdog, the flip's
store-and-return of the pre-flip position, the Moore outputs (``<layer>/enable`` per mode and
looping sub-state, the ``mode`` label with its sub-state) and the last-resort commands of
FAILSAFE with a stale state. Every :class:`.executive.Action` of the table is performed here, in
one place.

The executive node (quad_navigation/executive_node.py) turns messages into calls and
:class:`Effect` records into messages; the batch twin (:mod:`.batch_mission`) makes the same
calls on a fixed schedule and applies the same effects to the in-process closed loop. Calls:

- ``set_state(sample)``: a vehicle state (odom) sample; ``set_height_state``,
  ``set_nav_state``, ``set_loop_state``, ``set_plan``: the layers' latched states;
- ``request(event, t_s, **ctx)``: an operator request (take-off, land, flip, mission, mode
  changes, failsafe); ``goal(request, t_s)``: a position request; both answer (ok, message);
- ``tick(t_s, sticks, yaw_stick, state_fresh)``: the 50 Hz step;
- ``node_lost(node, t_s, why)`` / ``node_back(node, t_s)``: the supervision's findings, answered
  by the fault table (:mod:`.supervision`).

An executive that starts while the vehicle may already fly (a restarted process) begins with
:meth:`ExecutiveController.resume`: LANDED on the ground, else POSITION holding where it is.

After each call ``drain()`` returns the effects to carry out, in order: position references,
velocity references, attitude/thrust of last resort, diagnostics and log lines.
``enables()`` and ``label()`` are the Moore outputs of the current mode.

Units: SI, angles in rad, positions in the world ENU frame. Pure Python/numpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from quad_plant.core.rotation import wrap_angle

from .executive import (Action, Event, Executive, LAYERS, layer_enables, Mode, PositionRequest,
                        PositionSequencer, SequencerThresholds, TransitionResult)
from .fly_by_wire import (apply_deadband, FlyByWire, FlyByWireConfig, StickInput,
                          velocity_controller, world_to_yaw_frame)
from .supervision import fault_response, Response, Supervised

__all__ = ['ExecutiveConfig', 'ExecutiveController', 'Effect', 'VehicleSample',
           'LOOP_OPEN_LOOP', 'LOOP_CLOSED_LOOP', 'SUBSTATE_SEP']

#: a planned path whose z spans more than this plans its z (3-D mission) [m]
PLAN_Z_MOVES_M = 1e-3
#: Separator between the mode and its sub-state on ``mode`` (e.g. POSITION:XY).
SUBSTATE_SEP = ':'
#: looping/state values that mean the open-loop flip has taken the motors.
LOOP_OPEN_LOOP = ('LIFT_OFF', 'SPIN', 'SPINNING', 'COUNTER_SPIN')
#: looping/state values that mean the closed loop (angle + height) must come back on.
LOOP_CLOSED_LOOP = ('CONTROL_ACTIVATION', 'ABORTED')
#: the modes whose position or navigation layer flies on the estimate of the position: a lost
#: estimate (Supervised.ESTIMATOR) switches them off there
ESTIMATE_MODES = (Mode.TAKE_OFF, Mode.POSITION, Mode.LANDING, Mode.FLY_BY_WIRE, Mode.TRAJECTORY)


@dataclass(frozen=True)
class ExecutiveConfig:
    """The executive's settings (the node's parameters, copied once).

    Attributes:
        weight_n: m g of the vehicle [N] (the last-resort collective is a fraction of it).
        takeoff_height_m, takeoff_tolerance_m: TAKE_OFF climbs to this height; done when
            |z - it| < tolerance with the height automaton in HOVER.
        safe_altitude_m: flips are refused below this height [m].
        land_rate_m_s: descent rate of the height reference in LANDING / FAILSAFE [m/s].
        landed_height_m, landed_speed_m_s, landed_hold_s: on the ground when z and |v| stay
            below these for this long.
        mission_start_tolerance_m: a mission is refused farther than this from its start.
        loop_arm_timeout_s, loop_timeout_s: the looping node must start the flip within the
            first, and the whole LOOPING mode last at most the second (sim) [s].
        failsafe_thrust_fraction: last-resort collective with a stale state (x m g).
        yaw_rate_rad_s: yaw-reference rate at full yaw stick [rad/s].
        deadband: stick deadband (fraction of travel).
        degraded_land_after_s: a lost position layer that does not come back within this long
            (sim) turns the degraded hold into a landing [s].
        loss_confirm_s: a lost height, navigation or angle layer (or plant) that is not back
            within this long (sim) is confirmed lost: the fault table's full response (a
            landing, the position hold, FAILSAFE) follows the first, holding one [s].
        descent_gain_per_m_s: the last-resort collective with a lost height layer,
            T = m g (1 + k (v_z,ref - v_z)) [1/(m/s)] (a first-order descent, 1/(g k) = 0.5 s).
        fbw: FlyByWireConfig of the stick logic.
        sequencer: SequencerThresholds of the position sequencer.
    """

    weight_n: float
    takeoff_height_m: float = 1.0
    takeoff_tolerance_m: float = 0.1
    safe_altitude_m: float = 3.0
    land_rate_m_s: float = 0.5
    landed_height_m: float = 0.05
    landed_speed_m_s: float = 0.15
    landed_hold_s: float = 0.5
    mission_start_tolerance_m: float = 0.5
    loop_arm_timeout_s: float = 5.0
    loop_timeout_s: float = 15.0
    failsafe_thrust_fraction: float = 0.9
    yaw_rate_rad_s: float = 0.8
    deadband: float = 0.05
    degraded_land_after_s: float = 10.0
    loss_confirm_s: float = 0.5
    descent_gain_per_m_s: float = 0.2
    fbw: FlyByWireConfig = field(default_factory=FlyByWireConfig)
    sequencer: SequencerThresholds = field(default_factory=SequencerThresholds)


@dataclass(frozen=True)
class VehicleSample:
    """One vehicle state sample (what odom carries), world ENU.

    Attributes:
        t_s: stamp [s]. position_m: (3,) [m]. velocity_m_s: (3,) world [m/s]. yaw_rad: [rad].
    """

    t_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    yaw_rad: float


@dataclass(frozen=True)
class Effect:
    """Something the harness must do, in order.

    kind: 'position_ref' (value (x, y, z, yaw)), 'velocity_ref' ((vx_b, vy_b, yaw_rate)),
    'attitude_cmd' ((roll, pitch, yaw)), 'thrust_cmd' (thrust_n), 'diag' ((level, name,
    message, values dict); level 'OK' | 'WARN' | 'ERROR'), 'log' ((level, text); level 'info' |
    'warning' | 'error'), 'transition' (TransitionResult).
    """

    kind: str
    value: Any


class ExecutiveController:
    """Mode logic of the hybrid executive around the transition table (see the module doc).

    Args:
        config: ExecutiveConfig.
        initial_mode: LANDED for a vehicle on the ground; POSITION for an airborne start
            (the paper's experiments), holding ``initial_ref``.
        initial_ref: (x, y, z, yaw) held when starting in POSITION.
    """

    def __init__(self, config: ExecutiveConfig, initial_mode: Mode = Mode.LANDED,
                 initial_ref: Optional[Sequence[float]] = None) -> None:
        self.cfg = config
        self.exe = Executive(initial_mode)
        self.fbw = FlyByWire(config.fbw)
        r0 = PositionRequest(*(float(v) for v in initial_ref)) if initial_ref is not None \
            else PositionRequest(0.0, 0.0, 0.0, 0.0)
        self.seq = PositionSequencer(r0, config.sequencer)
        self.pos_hold = True            # POSITION holds a point (no request being sequenced)
        self.pending_goal = PositionRequest(0.0, 0.0, config.takeoff_height_m, 0.0)
        self.queued_goal: Optional[PositionRequest] = None   # a goal sent during TAKE_OFF
        self.ref: Optional[Tuple[float, float, float, float]] = \
            (r0.x_m, r0.y_m, r0.z_m, r0.yaw_rad) if initial_ref is not None else None
        self.state: Optional[VehicleSample] = None
        self.height_state = ''
        self.nav_state = ''
        self.loop_state = ''
        self.plan_start: Optional[Tuple[float, float]] = None
        self.plan_end: Optional[Tuple[float, float]] = None
        self.plan_end_z: Optional[float] = None     # a mission that plans its z: final z
        self.t_mode_s = 0.0
        self.t_last_tick: Optional[float] = None
        self.landed_since: Optional[float] = None
        self.preflip: Optional[Tuple[float, float, float, float]] = None
        self.failsafe_yaw = 0.0
        self.fs_was_stale = False
        self.fresh = False
        self.joy_was_active = False
        self.last_resort_diag_s = -1e9
        self.last_fbw = None            # the FlyByWireCommand of the last FLY_BY_WIRE tick
        self.lost: Dict[Supervised, str] = {}   # lost node -> why (supervision)
        self.lost_since: Dict[Supervised, float] = {}
        self.confirmed: set = set()              # lost nodes whose full response was applied
        self.degraded_since: Optional[float] = None
        self._effects: List[Effect] = []

    @classmethod
    def resume(cls, config: ExecutiveConfig, sample: VehicleSample,
               t_s: float) -> 'ExecutiveController':
        """An executive (re)started with the vehicle in an unknown state: from its first state
        sample, LANDED when it is on the ground (z below ``landed_height_m`` and |v| below
        ``landed_speed_m_s``), else POSITION:HOLD at the current pose (the position reference
        is emitted at once: the layers, which kept flying on their last inputs, get a hold
        here instead of an old goal)."""
        z = float(sample.position_m[2])
        speed = float(np.linalg.norm(sample.velocity_m_s))
        if z < config.landed_height_m and speed < config.landed_speed_m_s:
            ctl = cls(config, Mode.LANDED)
            ctl.set_state(sample)
            ctl._diag('OK', 'start', f'started on the ground (z = {z:.2f} m): LANDED',
                      z_m=z, speed_m_s=speed)
            return ctl
        pose = (float(sample.position_m[0]), float(sample.position_m[1]), z,
                float(sample.yaw_rad))
        ctl = cls(config, Mode.POSITION, initial_ref=pose)
        ctl.set_state(sample)
        ctl.t_mode_s = t_s
        ctl.hold(*pose)
        ctl._diag('WARN', 'start', f'started with the vehicle airborne (z = {z:.2f} m, '
                  f'|v| = {speed:.2f} m/s): POSITION:HOLD at the current pose',
                  z_m=z, speed_m_s=speed)
        ctl._log('warning', f'started airborne at z = {z:.2f} m: holding the current pose')
        return ctl

    # --- bookkeeping ---------------------------------------------------------------------------
    @property
    def mode(self) -> Mode:
        return self.exe.mode

    def drain(self) -> List[Effect]:
        """The effects produced since the last drain, in order."""
        out, self._effects = self._effects, []
        return out

    def _emit(self, kind: str, value: Any) -> None:
        self._effects.append(Effect(kind, value))

    def _diag(self, level: str, name: str, message: str, **values: Any) -> None:
        self._emit('diag', (level, name, message, values))

    def _log(self, level: str, text: str) -> None:
        self._emit('log', (level, text))

    def hovering(self) -> bool:
        return self.height_state == self.cfg.sequencer.hover_state

    def current_pose(self) -> Tuple[float, float, float, float]:
        if self.state is None:
            return (0.0, 0.0, 0.0, 0.0)
        p = self.state.position_m
        return (float(p[0]), float(p[1]), float(p[2]), float(self.state.yaw_rad))

    def ref_or_pose(self) -> Tuple[float, float, float, float]:
        return self.ref if self.ref is not None else self.current_pose()

    def set_ref(self, x: float, y: float, z: float, yaw: float, force: bool = False) -> None:
        """Apply a position reference; emitted when it changed (or ``force``)."""
        new = (float(x), float(y), float(z), wrap_angle(float(yaw)))
        if force or self.ref is None or any(abs(a - b) > 1e-6 for a, b in zip(new, self.ref)):
            self.ref = new
            self._emit('position_ref', new)

    def hold(self, x: float, y: float, z: float, yaw: float) -> None:
        """POSITION holds a point: the sequencer is reset to it (no sequencing).

        Always published (``force``): in FLY_BY_WIRE the reference's xy follows the vehicle
        without being published, so the layers re-enabled by the hold must get it now (found by
        the batch twin: the position layer flew back to a 1 s old reference)."""
        self.seq.reset(PositionRequest(x, y, z, wrap_angle(yaw)))
        self.pos_hold = True
        self.set_ref(x, y, z, yaw, force=True)

    # --- inputs ----------------------------------------------------------------------------
    def set_state(self, sample: VehicleSample) -> None:
        self.state = sample

    def set_height_state(self, value: str) -> None:
        self.height_state = value

    def set_plan(self, start_xy: Optional[Tuple[float, float]],
                 end_xy: Optional[Tuple[float, float]], end_z: Optional[float] = None) -> None:
        """The planned mission's ends (``planned_path``); ``end_z`` for a mission whose z is
        planned (it moves): the hold after it is at that z, and a mission cancelled midway
        holds the height the vehicle is at (not the height it started from)."""
        self.plan_start, self.plan_end = start_xy, end_xy
        self.plan_end_z = None if end_z is None else float(end_z)

    def set_plan_path(self, points_xyz) -> None:
        """set_plan from the planned path's (K, 3) points (z NaN or constant: planar)."""
        pts = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
        if pts.shape[0] == 0:
            self.set_plan(None, None)
            return
        z = pts[:, 2]
        moves = bool(np.all(np.isfinite(z)) and float(np.ptp(z)) > PLAN_Z_MOVES_M)
        self.set_plan((float(pts[0, 0]), float(pts[0, 1])),
                      (float(pts[-1, 0]), float(pts[-1, 1])),
                      float(z[-1]) if moves else None)

    def set_nav_state(self, value: str, t_s: float) -> None:
        self.nav_state = value
        if self.exe.mode is Mode.TRAJECTORY and value == 'DONE':
            self.request(Event.MISSION_DONE, t_s)

    def set_loop_state(self, value: str, t_s: float) -> None:
        self.loop_state = value
        if self.exe.mode is not Mode.LOOPING:
            return
        if value == 'DONE':
            self.request(Event.LOOP_DONE, t_s)
        elif value == 'RECOVERED':
            self.request(Event.LOOP_ABORTED, t_s)
        elif value.startswith('REFUSED'):
            self._diag('WARN', 'request', f'looping node refused the flip: {value}')
            self.request(Event.LOOP_ABORTED, t_s)
        elif value in LOOP_CLOSED_LOOP and self.preflip is not None:
            self.set_ref(*self.preflip, force=True)   # before the height layer is on

    # --- requests --------------------------------------------------------------------------
    def refuse(self, what: str, reason: str) -> Tuple[bool, str]:
        self._emit('event', (what, False, reason))
        self._log('warning', f'{what} refused: {reason}')
        self._diag('WARN', 'request', f'{what} refused: {reason}', mode=self.label())
        return False, reason

    def request(self, event: Event, t_s: float, **ctx: Any) -> Tuple[bool, str]:
        """Process one event; on success perform its action. (ok, message)."""
        res = self.exe.process(event, **ctx)
        if not res.accepted:
            return self.refuse(event.value, res.reason)
        self._emit('event', (event.value, True, ''))
        self._on_transition(res, t_s)
        return True, f'{res.source.value} -> {res.target.value} ({res.row})'

    def takeoff(self, t_s: float, missing_layers: Sequence[str] = ()) -> Tuple[bool, str]:
        """The take-off request; refused while a layer it needs is not up (named)."""
        if self.exe.mode is Mode.LANDED:
            missing = list(missing_layers) + [f'{n.value} (lost: {why})'
                                              for n, why in self.lost.items()]
            if not missing and not self.height_state:
                missing = ['height_controller (no height/state yet)']
            if missing:
                return self.refuse(Event.TAKEOFF.value,
                                   f'control layers not active: {", ".join(missing)}')
        return self.request(Event.TAKEOFF, t_s, state_fresh=self.fresh)

    def flip(self, t_s: float) -> Tuple[bool, str]:
        z = self.current_pose()[2]
        return self.request(Event.FLIP, t_s, hovering=self.hovering(), altitude_m=z,
                            safe_altitude_m=self.cfg.safe_altitude_m)

    def execute_mission(self, t_s: float) -> Tuple[bool, str]:
        plan_ready = self.nav_state == 'PLANNED'
        if plan_ready and self.exe.mode is Mode.POSITION and self.plan_start is not None \
                and self.state is not None:
            d = math.hypot(self.plan_start[0] - self.state.position_m[0],
                           self.plan_start[1] - self.state.position_m[1])
            if d > self.cfg.mission_start_tolerance_m:
                return self.refuse(
                    Event.MISSION_EXECUTE.value,
                    f'vehicle {d:.2f} m from the planned start (tolerance '
                    f'{self.cfg.mission_start_tolerance_m:g} m): send the waypoints again')
        return self.request(Event.MISSION_EXECUTE, t_s, plan_ready=plan_ready,
                            hovering=self.hovering())

    def goal(self, goal: PositionRequest, t_s: float) -> Tuple[bool, str]:
        """A position request (already validated against the envelope by the harness)."""
        self.pending_goal = goal
        if self.exe.mode is Mode.TAKE_OFF:
            # an operator who sends a goal while the vehicle is still climbing to the take-off
            # height means "go there next": keep it and sequence it once take-off is done
            self.queued_goal = goal
            self._diag('OK', 'request', f'goal ({goal.x_m:g}, {goal.y_m:g}, {goal.z_m:g}) '
                       'queued until take-off completes', mode=self.label())
            self._log('info', 'goal queued until take-off completes')
            return True, 'queued until take-off completes'
        return self.request(Event.GOAL, t_s)   # in POSITION a new goal restarts the sequence

    def toggle_mode(self, t_s: float) -> Tuple[bool, str]:
        """The joystick's mode button: fly-by-wire <-> position."""
        return self.request(Event.SET_POSITION if self.exe.mode is Mode.FLY_BY_WIRE
                            else Event.SET_FLY_BY_WIRE, t_s)

    # --- supervision: the fault table's responses -----------------------------------------
    def node_lost(self, node: Supervised, t_s: float, why: str = '') -> Response:
        """A supervised node's stream is lost: apply the fault table's response (emitted as
        diagnostics, requests and references); returns the response.

        The response comes in two steps. At once, the executive holds what the lost node did
        (the collective for the height layer, a braked level attitude for the position and
        navigation layers; the flip is abandoned at once), reported at WARN with the mode's
        sub-state naming the node: a node that was only late (a loaded machine) resumes its
        stream and nothing else happens. A node not back within ``loss_confirm_s`` is
        confirmed lost (ERROR) and the full response follows (a landing, the position hold,
        FAILSAFE); the position layer's level hold lasts ``degraded_land_after_s``."""
        node = Supervised(node)
        if node in self.lost:
            return fault_response(node, self.exe.mode)
        mode = self.exe.mode
        resp = fault_response(node, mode)
        self.lost[node] = why
        self.lost_since[node] = t_s
        self._diag('WARN', 'supervision', f'{node.value} lost in {self.label()}: {why}; '
                   f'response {resp.value}', node=node.value, response=resp.value,
                   t_s=f'{t_s:.4f}')
        self._log('warning', f'{node.value} lost ({why}): {resp.value}')
        x, y, z, _ = self.current_pose()
        _, _, _, ryaw = self.ref_or_pose()
        if resp is Response.LEVEL_HOLD and node is Supervised.POSITION:
            # at once: the executive brakes and levels (DEGRADED); the goal being sequenced is
            # kept for a layer that was only late; confirmed, the vehicle holds where it is.
            # (A lost estimate, ESTIMATOR, switches the position and navigation layers off
            # while it lasts: _mode_enables; degraded() then holds too.)
            self.degraded_since = t_s
        elif resp is Response.ABORT_FLIP:
            self._confirm(node, t_s)
        return resp

    def _confirm(self, node: Supervised, t_s: float) -> None:
        """The full response of a node still lost (see node_lost)."""
        self.confirmed.add(node)
        mode = self.exe.mode
        resp = fault_response(node, mode)
        waited = t_s - self.lost_since.get(node, t_s)
        self._diag('ERROR', 'supervision', f'{node.value} lost ({self.lost.get(node, "")}), '
                   f'not back after {waited:.2f} s: {resp.value}', node=node.value,
                   response=resp.value, confirmed=True, t_s=f'{t_s:.4f}')
        self._log('error', f'{node.value} still lost after {waited:.2f} s: {resp.value}')
        if resp is Response.LEVEL_HOLD:
            if mode is Mode.TAKE_OFF:
                self.request(Event.TAKEOFF_DONE, t_s)
            elif mode in (Mode.FLY_BY_WIRE, Mode.TRAJECTORY):   # (ESTIMATOR) hold, then land
                self.request(Event.SET_POSITION, t_s)
            x, y, z, _ = self.current_pose()
            _, _, _, ryaw = self.ref_or_pose()
            self.pos_hold = True
            self.set_ref(x, y, z, ryaw, force=True)    # the height layer holds this altitude
        elif resp is Response.HOLD_POSITION:
            self.request(Event.SET_POSITION, t_s)
        elif resp is Response.DESCENT_COLLECTIVE:
            if mode in (Mode.TAKE_OFF, Mode.POSITION, Mode.FLY_BY_WIRE, Mode.TRAJECTORY):
                self.request(Event.LAND, t_s)
            elif mode is Mode.LOOPING:
                self.request(Event.FAILSAFE, t_s)
        elif resp in (Response.STANDBY, Response.ABORT_FLIP):
            self.request(Event.FAILSAFE, t_s)
        elif resp is Response.STALE_STATE:
            if mode not in (Mode.LANDED, Mode.FAILSAFE):
                self.request(Event.STALE_STATE, t_s)

    def _confirm_losses(self, t_s: float) -> None:
        for node in list(self.lost):
            if node in self.confirmed:
                continue
            if t_s - self.lost_since[node] >= self.cfg.loss_confirm_s - 1e-9:
                self._confirm(node, t_s)

    def node_back(self, node: Supervised, t_s: float) -> None:
        """A lost node answers again: re-integrate it from the current vehicle state (a hold
        here, never a relaunch to an old goal)."""
        node = Supervised(node)
        if node not in self.lost:
            return
        del self.lost[node]
        self.lost_since.pop(node, None)
        confirmed = node in self.confirmed
        self.confirmed.discard(node)
        x, y, z, yaw = self.current_pose()
        _, _, _, ryaw = self.ref_or_pose()
        self._diag('OK', 'supervision', f'{node.value} is back in {self.label()}: '
                   're-integrated at the current state', node=node.value, t_s=f'{t_s:.4f}')
        self._log('info', f'{node.value} back')
        if node is Supervised.POSITION and self.degraded_since is not None:
            self.degraded_since = None
            if self.exe.mode is Mode.POSITION and confirmed:
                self.hold(x, y, z, ryaw)      # (a layer only late carries on with the goal)
        elif node is Supervised.ESTIMATOR:
            if self.exe.mode is Mode.POSITION and confirmed:
                self.hold(x, y, z, ryaw)      # at the estimate of now, not the drifted goal
        elif node is Supervised.HEIGHT and confirmed:
            rx, ry, _, ryaw = self.ref_or_pose()
            self.set_ref(rx, ry, z, ryaw, force=True)   # from where it is now (a descent
            #                                              goes on from here at land_rate)

    def estimator_health(self, health: str, t_s: float) -> bool:
        """The state estimator's health (estimator/state; both harnesses call this): STALE or
        DIVERGED is a lost ESTIMATOR until it reports OK again; True when that changed."""
        lost = Supervised.ESTIMATOR in self.lost
        if health in ('STALE', 'DIVERGED') and not lost:
            self.node_lost(Supervised.ESTIMATOR, t_s, f'state_estimator reports {health}')
            return True
        if health == 'OK' and lost:
            self.node_back(Supervised.ESTIMATOR, t_s)
            return True
        return False

    def degraded(self) -> bool:
        """The position layer is lost, or the estimate of the position (ESTIMATOR) in a mode
        that flies on it: the executive holds the attitude itself."""
        if self.degraded_since is not None and Supervised.POSITION in self.lost:
            return True
        return self.estimate_lost()

    def estimate_lost(self) -> bool:
        """The state estimator reports no usable position (STALE, DIVERGED) in a mode whose
        position or navigation layer flies on it: they are switched off (_mode_enables)."""
        return Supervised.ESTIMATOR in self.lost and self.exe.mode in ESTIMATE_MODES

    def degraded_for_s(self, t_s: float) -> float:
        """How long the degraded hold has lasted [s] (0 when not degraded)."""
        if self.degraded_since is not None and Supervised.POSITION in self.lost:
            return t_s - self.degraded_since
        if self.estimate_lost():
            return t_s - self.lost_since.get(Supervised.ESTIMATOR, t_s)
        return 0.0

    # --- transitions: the table's actions --------------------------------------------------
    def _on_transition(self, res: TransitionResult, t_s: float) -> None:
        if res.source is Mode.TAKE_OFF and res.target is not Mode.POSITION:
            self.queued_goal = None   # take-off did not complete: forget the queued goal
        self.t_mode_s = t_s
        self.landed_since = None
        x, y, z, yaw = self.current_pose()
        rx, ry, rz, ryaw = self.ref_or_pose()
        if res.source is Mode.TRAJECTORY and self.plan_end_z is not None:
            rz = z      # a 3-D mission left midway: hold the height it is at
        act = res.action
        if act is Action.CLIMB_TO_TAKEOFF_HEIGHT:
            self.set_ref(x, y, self.cfg.takeoff_height_m, yaw)
        elif act is Action.HOLD_CURRENT_POSITION:
            if res.source is Mode.TAKE_OFF:
                self.hold(rx, ry, rz, ryaw)
            elif res.source is Mode.FLY_BY_WIRE:
                self.hold(x, y, self.fbw.z_ref_m, ryaw)
            else:
                self.hold(x, y, rz, ryaw)
        elif act is Action.CANCEL_MISSION_HOLD:
            self.hold(x, y, rz, ryaw)
        elif act in (Action.SEQUENCE_GOAL, Action.CANCEL_MISSION_SEQUENCE_GOAL):
            if res.source is not Mode.POSITION:
                self.seq.reset(PositionRequest(x, y, rz, ryaw))
            self.seq.set_request(self.pending_goal)
            self.pos_hold = False
            self._sequence()
        elif act in (Action.START_FLY_BY_WIRE, Action.CANCEL_MISSION_START_FLY_BY_WIRE):
            self.fbw.reset(rz)
            self.set_ref(x, y, rz, ryaw)
        elif act is Action.START_MISSION:
            self.set_ref(rx, ry, rz, ryaw)
        elif act is Action.HOLD_FINAL_WAYPOINT:
            ex, ey = self.plan_end if self.plan_end is not None else (x, y)
            ez = self.plan_end_z if self.plan_end_z is not None else rz
            self.hold(ex, ey, ez, ryaw)
        elif act is Action.START_FLIP:
            self.preflip = (rx, ry, rz, ryaw)
        elif act is Action.RETURN_TO_PREFLIP:
            px, py, pz, pyaw = self.preflip if self.preflip is not None else (x, y, rz, ryaw)
            self.seq.reset(PositionRequest(px, py, pz, pyaw))
            self.seq.set_request(PositionRequest(px, py, pz, pyaw))
            self.pos_hold = False
            self._sequence()
        elif act is Action.DESCEND_AT_CURRENT_XY:
            self.set_ref(x, y, min(rz, z + 0.1), ryaw)
        elif act is Action.LEVEL_DESCENT:
            self.failsafe_yaw = ryaw if self.ref is not None else yaw
            self.set_ref(x, y, min(rz, z + 0.1) if self.fresh else rz, ryaw)
        elif act is Action.MOTORS_OFF:
            self.fbw.reset(0.0)
        msg = f'{res.source.value} -> {res.target.value} on {res.event.value} ({res.row})'
        self._log('info', f'transition {msg}')
        self._diag('OK', 'transition', f'transition {msg}', action=act.value, t_s=t_s)
        self._emit('transition', res)

    # --- the Moore outputs -----------------------------------------------------------------
    def substate(self) -> str:
        mode = self.exe.mode
        lost = self.lost
        if mode is not Mode.LANDED:
            if Supervised.ANGLE in lost:
                return 'ANGLE_LOST'
            if mode is Mode.FAILSAFE and Supervised.LOOPING in lost:
                return 'LOOP_LOST'
            if Supervised.HEIGHT in lost:
                return 'HEIGHT_LOST'
            if Supervised.NAVIGATION in lost and (
                    mode in (Mode.FLY_BY_WIRE, Mode.TRAJECTORY) or
                    (mode is Mode.POSITION and self.pos_hold)):
                return 'NAVIGATION_LOST'
            if self.estimate_lost() and mode in (Mode.TAKE_OFF, Mode.FLY_BY_WIRE,
                                                 Mode.TRAJECTORY):
                return 'ESTIMATOR_LOST'
        if mode in (Mode.POSITION, Mode.LANDING) and self.degraded():
            return 'DEGRADED'
        if mode is Mode.POSITION:
            return 'HOLD' if self.pos_hold else self.seq.substate.value
        if mode is Mode.FLY_BY_WIRE:
            return self.fbw.phase.value
        if mode is Mode.LOOPING:
            return self.loop_state if self.loop_state in LOOP_OPEN_LOOP + LOOP_CLOSED_LOOP \
                else 'ARMING'
        if mode is Mode.FAILSAFE:
            return 'DESCENT' if self.fresh else 'LAST_RESORT'
        return ''

    def label(self) -> str:
        """``mode`` as published: MODE or MODE:SUB (e.g. POSITION:XY)."""
        sub = self.substate()
        return self.exe.mode.value + (f'{SUBSTATE_SEP}{sub}' if sub else '')

    def enables(self) -> Dict[str, bool]:
        """``<layer>/enable`` of the current mode (and looping sub-state). A lost layer keeps
        its enable: one that was only late resumes at once, a restarted process starts from
        the current state (its first odom) with the executive's current reference."""
        return self._mode_enables()

    def _mode_enables(self) -> Dict[str, bool]:
        mode = self.exe.mode
        if mode is Mode.LOOPING:
            if self.loop_state in LOOP_OPEN_LOOP:
                return layer_enables(mode)
            if self.loop_state in LOOP_CLOSED_LOOP:
                return layer_enables(mode, 'CONTROL_ACTIVATION')
            # ARMING: the looping node is subscribing to imu; POSITION keeps flying meanwhile
            out = layer_enables(Mode.POSITION)
            out['looping'] = True
            return out
        out = layer_enables(mode)
        if self.estimate_lost():       # no position estimate: only the executive holds it
            out['position'] = False
            out['navigation'] = False
        return out

    # --- the periodic step -----------------------------------------------------------------
    def sticks_active(self, sticks: StickInput, yaw_stick: float) -> bool:
        db = self.cfg.deadband
        return (abs(apply_deadband(sticks.x, db)) > 0.0 or abs(apply_deadband(sticks.y, db)) > 0.0
                or abs(apply_deadband(sticks.throttle, db)) > 0.0 or yaw_stick != 0.0)

    def tick(self, t_s: float, sticks: StickInput = StickInput(), yaw_stick: float = 0.0,
             state_fresh: bool = True, went_stale: bool = False) -> None:
        """One executive step (50 Hz in the graph).

        Args:
            t_s: time [s].
            sticks: the pilot's sticks (neutral without a joystick).
            yaw_stick: the yaw stick after its deadband, in [-1, 1].
            state_fresh: a state sample came within the harness's timeout.
            went_stale: the state has just gone stale (once per episode).
        """
        dt = 0.0 if self.t_last_tick is None else max(0.0, t_s - self.t_last_tick)
        self.t_last_tick = t_s
        self.fresh = bool(state_fresh) and self.state is not None
        mode = self.exe.mode
        if went_stale:
            self._diag('ERROR', 'odom', 'odom stale', mode=self.label())
            if mode is not Mode.LANDED and mode is not Mode.FAILSAFE:
                self.request(Event.STALE_STATE, t_s)
                mode = self.exe.mode
        active = self.sticks_active(sticks, yaw_stick)
        if active and not self.joy_was_active and mode is not Mode.FLY_BY_WIRE:
            self.request(Event.JOY_ACTIVE, t_s)   # refused (with a reason) where not allowed
            mode = self.exe.mode
        self.joy_was_active = active
        o = self.state
        if o is not None:
            if mode is Mode.TAKE_OFF:
                if self.hovering() and self.ref is not None and \
                        abs(o.position_m[2] - self.ref[2]) < self.cfg.takeoff_tolerance_m:
                    self.request(Event.TAKEOFF_DONE, t_s)
                    if self.queued_goal is not None and self.exe.mode is Mode.POSITION:
                        self.pending_goal, self.queued_goal = self.queued_goal, None
                        self.request(Event.GOAL, t_s)
            elif mode is Mode.POSITION and not self.pos_hold:
                self._sequence()
            elif mode is Mode.FLY_BY_WIRE:
                self._fly_by_wire(t_s, dt, sticks, yaw_stick)
            elif mode in (Mode.LANDING, Mode.FAILSAFE):
                self._descend(t_s, dt, mode)
            elif mode is Mode.LOOPING:
                self._looping_watch(t_s)
        if self.exe.mode is Mode.POSITION and self.degraded() and \
                self.degraded_for_s(t_s) >= self.cfg.degraded_land_after_s - 1e-9:
            what = 'position estimate' if self.estimate_lost() else 'position layer'
            self._diag('ERROR', 'supervision', f'{what} not back within '
                       f'{self.cfg.degraded_land_after_s:g} s: landing')
            self.request(Event.LAND, t_s)
        self._confirm_losses(t_s)
        mode = self.exe.mode
        nav_held = Supervised.NAVIGATION in self.lost and \
            Supervised.NAVIGATION not in self.confirmed and \
            mode in (Mode.FLY_BY_WIRE, Mode.TRAJECTORY)
        if mode is Mode.FAILSAFE:
            self._failsafe_outputs(t_s)
        elif (self.degraded() or nav_held) and self.fresh:
            self._brake_level()
        if Supervised.HEIGHT in self.lost and mode is not Mode.LANDED and self.fresh:
            self._descent_collective(hold=Supervised.HEIGHT not in self.confirmed)

    def _sequence(self) -> None:
        o = self.state
        if o is None:
            return
        out = self.seq.update(None, o.position_m, o.velocity_m_s, o.yaw_rad, self.height_state)
        self.set_ref(*out.position_ref_m, out.yaw_ref_rad)

    def _fly_by_wire(self, t_s: float, dt: float, sticks: StickInput, yaw_stick: float) -> None:
        o = self.state
        cmd = self.fbw.update(t_s, sticks, o.position_m, o.velocity_m_s, o.yaw_rad)
        self.last_fbw = cmd
        _, _, _, ryaw = self.ref_or_pose()
        yaw_rate = self.cfg.yaw_rate_rad_s * yaw_stick
        ryaw = wrap_angle(ryaw + yaw_rate * dt)
        self._emit('velocity_ref', (float(cmd.v_ref_body_m_s[0]), float(cmd.v_ref_body_m_s[1]),
                                    yaw_rate))
        x, y = float(o.position_m[0]), float(o.position_m[1])
        if self.ref is None or abs(cmd.z_ref_m - self.ref[2]) > 1e-6 or \
                abs(wrap_angle(ryaw - self.ref[3])) > 1e-6:
            self.set_ref(x, y, cmd.z_ref_m, ryaw)
        else:
            self.ref = (x, y, self.ref[2], self.ref[3])
        if cmd.hold_request is not None:
            self.request(Event.SET_POSITION, t_s)

    def _descend(self, t_s: float, dt: float, mode: Mode) -> None:
        o = self.state
        if mode is Mode.FAILSAFE and not self.fresh:
            self.fs_was_stale = True
            return
        x, y, rz, ryaw = self.ref_or_pose()
        if self.fs_was_stale:   # the state is back: descend from where the vehicle is now
            self.fs_was_stale = False
            rz = min(rz, float(o.position_m[2]))
        rz = max(0.0, rz - self.cfg.land_rate_m_s * dt)
        if mode is Mode.LANDING:
            self.set_ref(x, y, rz, ryaw)
        else:
            self.set_ref(float(o.position_m[0]), float(o.position_m[1]), rz, ryaw)
        on_ground = (o.position_m[2] < self.cfg.landed_height_m
                     and float(np.max(np.abs(o.velocity_m_s))) < self.cfg.landed_speed_m_s)
        if not on_ground:
            self.landed_since = None
        elif self.landed_since is None:
            self.landed_since = t_s
        elif t_s - self.landed_since >= self.cfg.landed_hold_s:
            self.request(Event.LANDED, t_s)

    def _looping_watch(self, t_s: float) -> None:
        age = t_s - self.t_mode_s
        if self.loop_state not in LOOP_OPEN_LOOP + LOOP_CLOSED_LOOP and \
                age > self.cfg.loop_arm_timeout_s:
            self._diag('ERROR', 'request', 'the looping node did not start the flip within '
                       f'{self.cfg.loop_arm_timeout_s:g} s')
            self.request(Event.LOOP_ABORTED, t_s)
        elif age > self.cfg.loop_timeout_s:
            self._diag('ERROR', 'request',
                       f'flip not finished within {self.cfg.loop_timeout_s:g} s')
            self.request(Event.FAILSAFE, t_s)

    def _brake_level(self) -> None:
        """Brake to rest and level (the velocity loop toward zero), yaw held: the executive's
        attitude hold when the position layer is lost, and FAILSAFE's with a fresh state."""
        o = self.state
        v_body = world_to_yaw_frame(o.velocity_m_s[:2], o.yaw_rad)
        roll, pitch, _ = velocity_controller((0.0, 0.0), v_body, self.cfg.fbw)
        _, _, _, ryaw = self.ref_or_pose()
        self._emit('attitude_cmd', (roll, pitch, self.failsafe_yaw
                                    if self.exe.mode is Mode.FAILSAFE else ryaw))

    def _descent_collective(self, hold: bool = False) -> None:
        """The height layer is lost: the executive's collective from the vehicle model,
        T = m g (1 + k (v_z,ref - v_z)), clamped to [0.6, 1.4] m g. While the loss is not
        confirmed (``hold``) v_z,ref = 0: the altitude is held; then a controlled descent,
        v_z,ref = -land_rate (-0.2 m/s below 0.5 m), 0.7 m g below 0.25 m."""
        o = self.state
        z = float(o.position_m[2])
        if not hold and z < 0.25:
            # the last quarter metre: 0.7 m g settles it on the ground (the ground effect
            # would otherwise hold it hovering there; the touch-down is < 1 m/s)
            self._emit('thrust_cmd', 0.7 * self.cfg.weight_n)
            return
        vz_ref = 0.0 if hold else (-self.cfg.land_rate_m_s if z > 0.5 else -0.2)
        k = self.cfg.descent_gain_per_m_s
        f = 1.0 + k * (vz_ref - float(o.velocity_m_s[2]))
        self._emit('thrust_cmd', self.cfg.weight_n * min(1.4, max(0.6, f)))

    def _failsafe_outputs(self, t_s: float) -> None:
        """FAILSAFE: the executive drives the attitude (position/navigation layers are off)."""
        if self.fresh:
            self._brake_level()
            return
        # stale state: publisher of last resort -- level attitude and a reduced collective
        thrust = self.cfg.failsafe_thrust_fraction * self.cfg.weight_n
        self._emit('attitude_cmd', (0.0, 0.0, self.failsafe_yaw))
        self._emit('thrust_cmd', thrust)
        if t_s - self.last_resort_diag_s >= 1.0:
            self.last_resort_diag_s = t_s
            self._diag('ERROR', 'failsafe',
                       'odom stale: the executive publishes a level attitude_cmd and a '
                       f'{self.cfg.failsafe_thrust_fraction:.0%} m g thrust_cmd '
                       '(publisher of last resort)', thrust_n=thrust)


def layers_of(enables: Dict[str, bool]) -> Tuple[str, ...]:
    """The enabled layers, in LAYERS order (for logs)."""
    return tuple(name for name in LAYERS if enables.get(name))

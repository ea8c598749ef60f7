"""Fly-by-wire velocity layer (MODEL_SPEC section 6.7, paper section 4.4).

The pilot's sticks give velocity references in the yaw-aligned body frame (x forward, y left;
FLU), a P velocity controller gives the roll/pitch references

    theta_ref = sat_8deg(K_v (v_ref,x_B - v_x_B)),   phi_ref = -sat_8deg(K_v (v_ref,y_B - v_y_B)),

with K_v = 0.15 rad/(m/s) [PROP margin below the no-overshoot limit 0.19]. The throttle stick
changes the height reference only while the sticks are at rest (|v_ref| < 0.05 m/s and
|v| < 0.2 m/s). When the sticks are released the vehicle brakes with v_ref = 0 and, once at
rest, a single position-hold request at the current position is returned [PROP].

Angles in rad, speeds in m/s, positions in m (world ENU). Pure numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Tuple

import numpy as np

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_plant.core.params import VehicleParams

__all__ = [
    'FlyByWireConfig',
    'StickInput',
    'HoldRequest',
    'FlyByWireCommand',
    'FbwPhase',
    'FlyByWire',
    'apply_deadband',
    'map_sticks',
    'world_to_yaw_frame',
    'velocity_controller',
]


@dataclass(frozen=True)
class FlyByWireConfig:
    """Fly-by-wire settings (node parameters are copied into this once).

    Attributes:
        k_v_rad_per_m_s: velocity P gain K_v [rad/(m/s)] ([PROP] 0.15).
        tilt_limit_rad: roll/pitch reference clamp [rad] (Table 2: 8 deg).
        v_max_m_s: velocity at full stick [m/s] (Table 2: 2 m/s).
        deadband: stick deadband (fraction of full travel, 0..1).
        scale_x, scale_y, scale_throttle: stick scale/sign per axis (joystick mapping).
        throttle_rate_m_s: height-reference rate at full throttle [m/s] ([PROP] 0.5).
        rest_v_ref_m_s: |v_ref| below this counts as sticks at rest [m/s] (0.05).
        rest_v_m_s: |v| below this counts as vehicle at rest [m/s] (0.2).
        drag_per_s: linear horizontal drag d of the vehicle [1/s] for the feed-forward
            atan(d v_ref / g) ([PROP] default: the OS4's 0.1505, models.horizontal_drag_per_s of
            quad_control.core.design; 0 switches the feed-forward off).
        gravity_m_s2: g of the feed-forward [m/s^2].
    """

    k_v_rad_per_m_s: float = 0.15
    tilt_limit_rad: float = math.radians(TILT_LIMIT_DEG)
    v_max_m_s: float = 2.0
    deadband: float = 0.05
    scale_x: float = 1.0
    scale_y: float = 1.0
    scale_throttle: float = 1.0
    throttle_rate_m_s: float = 0.5
    rest_v_ref_m_s: float = 0.05
    rest_v_m_s: float = 0.2
    drag_per_s: float = 0.1505
    gravity_m_s2: float = VehicleParams.gravity_m_s2

    def __post_init__(self) -> None:
        if not self.k_v_rad_per_m_s > 0.0:
            raise ValueError(f'k_v_rad_per_m_s must be > 0, got {self.k_v_rad_per_m_s}')
        if not 0.0 < self.tilt_limit_rad < math.pi / 2:
            raise ValueError(f'tilt_limit_rad must be in (0, pi/2), got {self.tilt_limit_rad}')
        if not self.v_max_m_s > 0.0:
            raise ValueError(f'v_max_m_s must be > 0, got {self.v_max_m_s}')
        if not 0.0 <= self.deadband < 1.0:
            raise ValueError(f'deadband must be in [0, 1), got {self.deadband}')
        if not self.throttle_rate_m_s >= 0.0:
            raise ValueError(f'throttle_rate_m_s must be >= 0, got {self.throttle_rate_m_s}')
        if not (math.isfinite(self.drag_per_s) and self.drag_per_s >= 0.0):
            raise ValueError(f'drag_per_s must be finite and >= 0, got {self.drag_per_s}')
        if not self.gravity_m_s2 > 0.0:
            raise ValueError(f'gravity_m_s2 must be > 0, got {self.gravity_m_s2}')


@dataclass(frozen=True)
class StickInput:
    """Raw stick values in [-1, 1]: x forward, y left, throttle up (after axis selection)."""

    x: float = 0.0
    y: float = 0.0
    throttle: float = 0.0


@dataclass(frozen=True)
class HoldRequest:
    """Position-hold request issued when the sticks are released and the vehicle is at rest.

    Attributes:
        position_m: (3,) world position to hold [m] (z = current height reference).
        yaw_rad: yaw to hold [rad].
    """

    position_m: Tuple[float, float, float]
    yaw_rad: float


class FbwPhase(enum.Enum):
    """Fly-by-wire sub-state."""

    ACTIVE = 'ACTIVE'      # sticks deflected: velocity control
    BRAKING = 'BRAKING'    # sticks released, v_ref = 0 until at rest
    HOLD = 'HOLD'          # hold requested; velocity loop keeps v_ref = 0


@dataclass(frozen=True)
class FlyByWireCommand:
    """One fly-by-wire output.

    Attributes:
        roll_ref_rad, pitch_ref_rad: attitude references (clamped) [rad].
        v_ref_body_m_s: (2,) velocity reference in the yaw-aligned frame [m/s].
        z_ref_m: height reference after the throttle gate [m].
        throttle_applied: the throttle changed z_ref this step.
        sticks_at_rest: |v_ref| < rest_v_ref and |v| < rest_v.
        hold_request: set once, on the step where a release is converted into a hold.
        phase: FbwPhase.
        saturated: a tilt reference hit the clamp.
    """

    roll_ref_rad: float
    pitch_ref_rad: float
    v_ref_body_m_s: Tuple[float, float]
    z_ref_m: float
    throttle_applied: bool
    sticks_at_rest: bool
    hold_request: Optional[HoldRequest]
    phase: FbwPhase
    saturated: bool


def apply_deadband(value: float, deadband: float) -> float:
    """Continuous deadband: 0 inside |s| <= db, then rescaled so +-1 maps to +-1."""
    s = float(np.clip(value, -1.0, 1.0))
    if abs(s) <= deadband:
        return 0.0
    return math.copysign((abs(s) - deadband) / (1.0 - deadband), s)


def map_sticks(sticks: StickInput, config: FlyByWireConfig) -> Tuple[np.ndarray, float]:
    """Sticks -> (v_ref_body (2,) [m/s], throttle command in [-1, 1]).

    The speed is clipped to v_max_m_s in magnitude (a diagonal stick does not exceed it).
    """
    sx = apply_deadband(sticks.x * config.scale_x, config.deadband)
    sy = apply_deadband(sticks.y * config.scale_y, config.deadband)
    st = apply_deadband(sticks.throttle * config.scale_throttle, config.deadband)
    v = config.v_max_m_s * np.array([sx, sy])
    speed = float(np.hypot(v[0], v[1]))
    if speed > config.v_max_m_s:
        v *= config.v_max_m_s / speed
    return v, st


def world_to_yaw_frame(v_world_xy, yaw_rad: float) -> np.ndarray:
    """Rotate a world (ENU) horizontal vector into the yaw-aligned body frame (FLU)."""
    v = np.asarray(v_world_xy, dtype=float)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def velocity_controller(v_ref_body, v_body, config: FlyByWireConfig
                        ) -> Tuple[float, float, bool]:
    """P velocity controller of section 6.7 with the drag feed-forward (module docstring).

    theta_ref = sat(K_v e_x + atan(d v_ref,x / g)), phi_ref = -sat(K_v e_y + atan(d v_ref,y / g)).

    Args:
        v_ref_body: (2,) reference in the yaw-aligned frame [m/s].
        v_body: (2,) measured velocity in the same frame [m/s].
        config: FlyByWireConfig.

    Returns:
        (roll_ref_rad, pitch_ref_rad, saturated).
    """
    e = np.asarray(v_ref_body, dtype=float) - np.asarray(v_body, dtype=float)
    lim = config.tilt_limit_rad
    v_ref = np.asarray(v_ref_body, dtype=float)
    ff = np.arctan(config.drag_per_s * v_ref / config.gravity_m_s2)
    pitch_raw = config.k_v_rad_per_m_s * e[0] + float(ff[0])
    roll_raw = -(config.k_v_rad_per_m_s * e[1] + float(ff[1]))
    sat = abs(pitch_raw) > lim or abs(roll_raw) > lim
    return float(np.clip(roll_raw, -lim, lim)), float(np.clip(pitch_raw, -lim, lim)), sat


class FlyByWire:
    """Stateful fly-by-wire layer: stick mapping, velocity loop, throttle gate, release hold.

    Call reset(z_ref_m) when the mode is entered, then update() at the navigation rate.
    """

    def __init__(self, config: Optional[FlyByWireConfig] = None) -> None:
        self.config = config if config is not None else FlyByWireConfig()
        self._z_ref = 0.0
        self._phase = FbwPhase.HOLD
        self._t_last: Optional[float] = None

    @property
    def z_ref_m(self) -> float:
        """Current height reference [m]."""
        return self._z_ref

    @property
    def phase(self) -> FbwPhase:
        """Current sub-state."""
        return self._phase

    def reset(self, z_ref_m: float) -> None:
        """Enter fly-by-wire holding z_ref_m (sticks assumed at rest)."""
        self._z_ref = float(z_ref_m)
        self._phase = FbwPhase.HOLD
        self._t_last = None

    def update(self, t_s: float, sticks: StickInput, position_m, velocity_world_m_s,
               yaw_rad: float) -> FlyByWireCommand:
        """One step.

        Args:
            t_s: time [s] (the throttle integrates over the time since the last call).
            sticks: StickInput.
            position_m: (3,) world position [m].
            velocity_world_m_s: (2,) or (3,) world velocity [m/s].
            yaw_rad: current yaw [rad].

        Returns:
            FlyByWireCommand.
        """
        cfg = self.config
        dt = 0.0 if self._t_last is None else max(float(t_s) - self._t_last, 0.0)
        self._t_last = float(t_s)
        v_ref, throttle = map_sticks(sticks, cfg)
        v_body = world_to_yaw_frame(np.asarray(velocity_world_m_s, dtype=float)[:2], yaw_rad)
        v_ref_norm = float(np.hypot(v_ref[0], v_ref[1]))
        v_norm = float(np.hypot(v_body[0], v_body[1]))
        sticks_resting = v_ref_norm < cfg.rest_v_ref_m_s
        at_rest = sticks_resting and v_norm < cfg.rest_v_m_s
        hold: Optional[HoldRequest] = None
        if not sticks_resting:
            self._phase = FbwPhase.ACTIVE
        elif self._phase is FbwPhase.ACTIVE:
            self._phase = FbwPhase.BRAKING
        if self._phase is FbwPhase.BRAKING and at_rest:
            pos = np.asarray(position_m, dtype=float)
            hold = HoldRequest(position_m=(float(pos[0]), float(pos[1]), self._z_ref),
                               yaw_rad=float(yaw_rad))
            self._phase = FbwPhase.HOLD
        throttle_applied = False
        if at_rest and throttle != 0.0 and dt > 0.0:
            self._z_ref += cfg.throttle_rate_m_s * throttle * dt
            throttle_applied = True
        roll, pitch, sat = velocity_controller(v_ref, v_body, cfg)
        return FlyByWireCommand(
            roll_ref_rad=roll, pitch_ref_rad=pitch,
            v_ref_body_m_s=(float(v_ref[0]), float(v_ref[1])), z_ref_m=self._z_ref,
            throttle_applied=throttle_applied, sticks_at_rest=at_rest, hold_request=hold,
            phase=self._phase, saturated=sat)

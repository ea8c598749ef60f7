"""Mission preparation and online LQT tracking (MODEL_SPEC sections 6.10, 8, 9.3).

Glue between the planner and the tracker that the navigation node and the batch experiments
share: prepare_mission() turns waypoints (planar, or 3-D: z planned with x and y) into a sampled
reference (the Ho-Cook plan for LQT, the constant-speed polyline for LQT*; position, velocity
and acceleration, ``MissionPlan.reference_point``) and precomputes the LQT of x and y; MissionTracker gives
the clamped attitude references at mission time t; PositionWaypointStepper is the E2 "POS"
variant (next waypoint when |e| < 0.1 m and |v| < 0.2 m/s).

Two options close gaps of the bare LQT (both off by default, so existing callers keep their
behaviour):

- ``workspace_limit_m`` (Table 2, "max position 5.25 m"): the planned reference must stay in
  the workspace; the planner refines where the spline bulges out and refuses the mission
  (PlannerError, a ValueError, with the reason) if it cannot.
- ``handover=True``: the terminal weight P is small, so the LQT gains and feed-forward fade
  to zero over the last ~3 s of the horizon and a vehicle that needs a steady tilt (rotor
  imbalance) drifts off the final waypoint. With the option the tracker reports ``done`` at
  the start of that fade (LqtPlan.fade_start_step, inside the hold), so the executive hands
  over to position hold at the final waypoint while the LQT is still at full gain.

Angles in rad except the LQT output u (deg). Pure numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Tuple, Union

import numpy as np

from .hocook import (HoCookTrajectory, PlannerError, PolylineReference, plan_hocook,
                     straight_line_reference, workspace_bounds)
from .lqt import (FADE_GAIN_RTOL, HOLD_S, TABLE3_P, TABLE3_Q, TABLE3_R, TILT_LIMIT_DEG, TS_S,
                  LqtPlan, plan_lqt)

#: waypoints whose z spread is within this are a flat mission (planned in xy, z held) [m]
Z_FLAT_TOL_M = 1e-6
#: the z side of a 3-D workspace box: z is bounded by the waypoint envelope, not Table 2 [m]
Z_UNBOUNDED_M = 1e4

__all__ = [
    'MissionVariant',
    'MissionPlan',
    'MissionCommand',
    'prepare_mission',
    'lqt_to_attitude',
    'MissionTracker',
    'PositionWaypointStepper',
]


class MissionVariant(enum.Enum):
    """LQT: track the Ho-Cook plan. LQT_STAR: track the straight legs at constant speed."""

    LQT = 'LQT'
    LQT_STAR = 'LQT_STAR'


@dataclass(frozen=True, eq=False)
class MissionPlan:
    """A prepared mission.

    Attributes:
        variant: MissionVariant.
        trajectory: the HoCookTrajectory (LQT) or PolylineReference (LQT*).
        t_s: (M,) reference sample times [s].
        reference_xy: (M, 2) sampled reference [m] (before the hold).
        lqt: the precomputed LqtPlan (reference + hold).
        waypoints: (m, 2) waypoints as requested (after duplicate removal).
        handover_step: LQT step at which the tracker reports done and hands over to position
            hold (the start of the gain fade, never before the end of the reference), or
            None: done at the end of the horizon.
        workspace_m: (2, 2) workspace box [[x_min, x_max], [y_min, y_max]] [m] the reference
            was checked against, or None.
    """

    variant: MissionVariant
    trajectory: Union[HoCookTrajectory, PolylineReference]
    t_s: np.ndarray
    reference_xy: np.ndarray
    lqt: LqtPlan
    waypoints: np.ndarray
    handover_step: Optional[int] = None
    workspace_m: Optional[np.ndarray] = None
    reference_vel: Optional[np.ndarray] = None
    reference_acc: Optional[np.ndarray] = None
    reference_z: Optional[np.ndarray] = None

    @property
    def is_3d(self) -> bool:
        """z is planned (the reference carries z, vz, az); False: a planar mission."""
        return self.reference_z is not None

    def reference_point(self, step: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The instantaneous reference the tracker follows at LQT step ``step``: (position,
        velocity, acceleration), each (3,) [m, m/s, m/s^2]; z is NaN for a planar mission (the
        height layer holds its own reference there).

        Within the reference it is the sampled plan (the timed Ho-Cook point for LQT, the
        straight-line ideal for LQT*); in the hold after it, the final point at rest.
        """
        m = self.reference_xy.shape[0]
        k = min(max(int(step), 0), self.lqt.horizon)
        pos = np.full(3, np.nan)
        vel = np.zeros(3)
        acc = np.zeros(3)
        j = min(k, m - 1)
        pos[:2] = self.reference_xy[j]
        if self.reference_z is not None:
            pos[2] = self.reference_z[j]
        if k < m and self.reference_vel is not None:
            d = self.reference_vel.shape[1]
            vel[:d] = self.reference_vel[k]
            acc[:d] = self.reference_acc[k]
        return pos, vel, acc

    @property
    def handover_s(self) -> Optional[float]:
        """Mission time of the handover [s] (None without handover)."""
        return None if self.handover_step is None else self.handover_step * self.lqt.ts_s

    @property
    def reference_duration_s(self) -> float:
        """Duration of the planned reference without the hold [s] (T_total of the plan)."""
        return float(self.trajectory.duration_s)

    @property
    def duration_s(self) -> float:
        """Horizon length, reference + hold [s]."""
        return self.lqt.duration_s

    def planned_path(self) -> np.ndarray:
        """(K, 2) path to show the operator (`planned_path`): the reference every 0.1 s."""
        return self.planned_path_3d()[:, :2]

    def planned_path_3d(self) -> np.ndarray:
        """(K, 3) the same with the planned z (NaN for a planar mission)."""
        m = self.reference_xy.shape[0]
        z = self.reference_z if self.reference_z is not None else np.full(m, np.nan)
        full = np.column_stack([self.reference_xy, z])
        step = max(int(round(0.1 / self.lqt.ts_s)), 1)
        path = full[::step]
        if not np.array_equal(path[-1], full[-1], equal_nan=True):
            path = np.vstack([path, full[-1]])
        return path


def prepare_mission(waypoints_xy, variant: MissionVariant = MissionVariant.LQT,
                    v_nom: float = 1.0, v_max: float = 2.0, a_max: float = 0.5,
                    refine_eps_m: Optional[float] = None, line_speed_m_s: float = 2.0,
                    q=TABLE3_Q, r=TABLE3_R, p=TABLE3_P, ts_s: float = TS_S,
                    hold_s: float = HOLD_S, workspace_limit_m=None, handover: bool = False,
                    handover_gain_rtol: float = FADE_GAIN_RTOL) -> MissionPlan:
    """Plan and precompute a mission (planar, or with its z planned).

    Args:
        waypoints_xy: (m, 2) waypoints [m] (world x, y), or (m, 3) with z: z(t) is then planned
            with x and y by the same Ho-Cook spline (one timing and time scaling for all axes,
            so v_max and a_max bound the 3-D speed and acceleration; LQT*: the 3-D polyline),
            the LQT tracks x and y and the height layer follows the planned z
            (``reference_point``). Waypoints with one z are planned in xy exactly like a planar
            mission, with a constant z reference. The first is normally the current position.
        variant: MissionVariant.LQT (Ho-Cook plan) or LQT_STAR (polyline at line_speed_m_s).
        v_nom, v_max, a_max, refine_eps_m: planner settings (see plan_hocook).
        line_speed_m_s: LQT* speed along the legs [m/s].
        q, r, p: LQT weights per axis (default Table 3).
        ts_s: LQT sample time [s].
        hold_s: hold after the reference [s].
        workspace_limit_m: None, a scalar L (|x|, |y| <= L: Table 2's 5.25 m) or a (2, 2)
            box [m]. The waypoints and the whole reference must lie inside it (the Ho-Cook
            plan is refined where it bulges out; see plan_hocook).
        handover: report done at the start of the end-of-horizon gain fade (inside the
            hold) instead of at the end of the horizon.
        handover_gain_rtol: the relative gain deviation that marks the fade start.

    Returns:
        MissionPlan.

    Raises:
        PlannerError (a ValueError): bad waypoints, or the reference cannot be kept in the
            workspace (the message says where it leaves it).
    """
    wp = np.asarray(waypoints_xy, dtype=float)
    if wp.ndim != 2 or wp.shape[1] not in (2, 3):
        raise ValueError(f'waypoints_xy must have shape (m, 2) or (m, 3), got {wp.shape}')
    z_const: Optional[float] = None
    if wp.shape[1] == 3 and float(np.ptp(wp[:, 2])) <= Z_FLAT_TOL_M:
        # a flat mission: planned in xy exactly as a planar one, z held at its height
        z_const = float(wp[0, 2])
        wp = wp[:, :2]
    dim = wp.shape[1]
    ws = workspace_limit_m
    if ws is not None and dim == 3:
        # Table 2's workspace bounds x and y; z is bounded by the waypoint envelope
        box2 = workspace_bounds(ws if np.ndim(ws) == 0 else np.asarray(ws, float)[:2], 2)
        ws = np.vstack([box2, [[-Z_UNBOUNDED_M, Z_UNBOUNDED_M]]])
    traj: Union[HoCookTrajectory, PolylineReference]
    if variant is MissionVariant.LQT:
        traj = plan_hocook(wp, v_nom=v_nom, v_max=v_max, a_max=a_max,
                           refine_eps_m=refine_eps_m, workspace_limit_m=ws)
        original = traj.original_waypoints
    else:
        traj = straight_line_reference(wp, speed_m_s=line_speed_m_s)
        original = traj.waypoints
    t, pos_all, vel_all, acc_all = traj.sample(ts_s)
    pos = pos_all[:, :2]
    ref_z = None
    if dim == 3:
        ref_z = pos_all[:, 2].copy()
    elif z_const is not None:
        ref_z = np.full(pos.shape[0], z_const)
    box = None
    if workspace_limit_m is not None:
        box = workspace_bounds(workspace_limit_m if np.ndim(workspace_limit_m) == 0 else
                               np.asarray(workspace_limit_m, float)[:2], 2)
        # the polyline of LQT* stays inside a box that holds its vertices; the sampled spline
        # is checked again (the planner checks a dense grid, the LQT sees these samples)
        tol = 1e-6
        out = np.any((pos < box[None, :, 0] - tol) | (pos > box[None, :, 1] + tol), axis=1)
        if np.any(out):
            i = int(np.argmax(out))
            raise PlannerError(f'reference sample {i} {pos[i].round(3).tolist()} is outside '
                               f'the workspace {box.tolist()} m')
    lqt = plan_lqt(pos, q=q, r=r, p=p, ts_s=ts_s, hold_s=hold_s)
    handover_step = None
    if handover:
        handover_step = max(lqt.fade_start_step(handover_gain_rtol), lqt.n_reference)
        handover_step = min(handover_step, lqt.horizon)
    return MissionPlan(variant=variant, trajectory=traj, t_s=t, reference_xy=pos, lqt=lqt,
                       waypoints=original, handover_step=handover_step, workspace_m=box,
                       reference_vel=vel_all, reference_acc=acc_all, reference_z=ref_z)


def lqt_to_attitude(u_xy_deg, yaw_rad: float,
                    tilt_limit_deg: float = TILT_LIMIT_DEG) -> Tuple[float, float]:
    """World-frame LQT output -> (roll_ref, pitch_ref) [rad] (section 6.6 / 6.10 rotation).

    theta_ref = sat(c_psi u_x + s_psi u_y), phi_ref = -sat(-s_psi u_x + c_psi u_y).
    """
    ux, uy = float(u_xy_deg[0]), float(u_xy_deg[1])
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    lim = tilt_limit_deg
    pitch = min(max(c * ux + s * uy, -lim), lim)
    roll = -min(max(-s * ux + c * uy, -lim), lim)
    return math.radians(roll), math.radians(pitch)


@dataclass(frozen=True)
class MissionCommand:
    """Output of MissionTracker.update.

    Attributes:
        roll_ref_rad, pitch_ref_rad: attitude references [rad] (clamped to +-8 deg).
        u_deg: (u_x, u_y) world-frame LQT output after the clamp [deg].
        saturated: the LQT output hit the clamp this step.
        step: LQT step index used.
        reference_xy: (x, y) reference at this step [m].
        done: the tracker is finished: the horizon (reference + hold) is over, or, with a
            handover plan (MissionPlan.handover_step), the gain fade starts; the executive
            then holds position at reference_xy (the final waypoint).
        reference: (position, velocity, acceleration) of the instantaneous reference at this
            step, each (3,) world [m, m/s, m/s^2] (MissionPlan.reference_point; z NaN for a
            planar plan).
    """

    roll_ref_rad: float
    pitch_ref_rad: float
    u_deg: Tuple[float, float]
    saturated: bool
    step: int
    reference_xy: Tuple[float, float]
    done: bool
    reference: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]] = None


class MissionTracker:
    """Online part of the LQT: u_k = -K_k x_k + K^v_k v_{k+1}, clamp, rotate by yaw.

    Args:
        mission: MissionPlan.
        t_start_s: mission start time [s] (step k = round((t - t_start) / T_s)).
    """

    def __init__(self, mission: MissionPlan, t_start_s: float) -> None:
        self.mission = mission
        self.t_start_s = float(t_start_s)
        self.saturated_steps = 0
        self.steps = 0

    def update(self, t_s: float, position_xy, velocity_xy, yaw_rad: float) -> MissionCommand:
        """Attitude references at time t_s from the measured world x, y state.

        Args:
            t_s: time [s].
            position_xy: (2,) world position [m].
            velocity_xy: (2,) world velocity [m/s].
            yaw_rad: current yaw [rad].
        """
        plan = self.mission.lqt
        k_raw = int(round((float(t_s) - self.t_start_s) / plan.ts_s))
        k = min(max(k_raw, 0), plan.horizon - 1)
        x = np.array([[position_xy[0], velocity_xy[0]], [position_xy[1], velocity_xy[1]]],
                     dtype=float)
        c = plan.control(k, x)
        roll, pitch = lqt_to_attitude(c.u_deg, yaw_rad, plan.tilt_limit_deg)
        self.steps += 1
        self.saturated_steps += int(c.saturated)
        ref = plan.reference[k]
        end = plan.horizon if self.mission.handover_step is None else self.mission.handover_step
        return MissionCommand(roll_ref_rad=roll, pitch_ref_rad=pitch,
                              u_deg=(float(c.u_deg[0]), float(c.u_deg[1])),
                              saturated=c.saturated, step=k,
                              reference_xy=(float(ref[0]), float(ref[1])),
                              done=k_raw >= end,
                              reference=self.mission.reference_point(k))


class PositionWaypointStepper:
    """E2 "POS" variant: command waypoints one by one to the position sequencer; the next is
    released when |e| < reach_m and |v| < speed_m_s (MODEL_SPEC 9.3: 0.1 m, 0.2 m/s)."""

    def __init__(self, waypoints, reach_m: float = 0.1, speed_m_s: float = 0.2) -> None:
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.reach_m = float(reach_m)
        self.speed_m_s = float(speed_m_s)
        self.index = 0

    @property
    def done(self) -> bool:
        """The last waypoint has been reached."""
        return self.index >= self.waypoints.shape[0]

    def update(self, position, velocity) -> Optional[np.ndarray]:
        """Current target waypoint (None when done); advances when it is reached."""
        if self.done:
            return None
        pos = np.asarray(position, dtype=float)
        vel = np.asarray(velocity, dtype=float)
        dim = self.waypoints.shape[1]
        e = float(np.linalg.norm(self.waypoints[self.index] - pos[:dim]))
        if e < self.reach_m and float(np.linalg.norm(vel[:dim])) < self.speed_m_s:
            self.index += 1
            if self.done:
                return None
        return self.waypoints[self.index]

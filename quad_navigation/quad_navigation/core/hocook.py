"""Modified Ho-Cook 4-3-...-3-4 trajectory planner (MODEL_SPEC section 7).

Waypoints X_1..X_m in R^d (d = 2 for the constant-altitude missions, any d works) are
interpolated by a quartic first segment, cubic middle segments and a quartic last segment,
C2 continuous, with zero velocity and acceleration at both ends. The interior knot
velocities solve the tridiagonal system M V = A (scipy's banded solver); m = 3 and m = 2 are the
special cases of section 7. Segment durations start from the chord lengths (t_k = |D_k| /
v_nom) and are scaled uniformly until the peak speed and acceleration meet v_max / a_max.
An optional "modified Taylor" refinement inserts chord midpoints where the spline deviates
from the chord by more than epsilon (at most 6 rounds). An optional workspace limit (Table 2,
"max position 5.25 m") is enforced the same way: chord midpoints are inserted into the segments
whose spline leaves the workspace box until the whole trajectory is inside it (at most 6
rounds), and the plan is refused with a PlannerError naming the peak if it still is not.
Uniform time scaling cannot help here: it changes the timing, never the path.

Times are in s, positions in m (world ENU), velocities in m/s, accelerations in m/s^2.
Pure numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = [
    'HoCookTrajectory',
    'PolylineReference',
    'PlannerError',
    'MAX_REFINEMENT_ROUNDS',
    'SAMPLES_PER_SEGMENT',
    'plan_hocook',
    'solve_tridiagonal',
    'hocook_knot_velocities',
    'hocook_coefficients',
    'polyline_deviation',
    'straight_line_reference',
    'workspace_bounds',
]

#: Upper bound on the refinement rounds (MODEL_SPEC section 7).
MAX_REFINEMENT_ROUNDS = 6
#: Dense grid used to find the peak speed and acceleration (section 7 asks for >= 400).
SAMPLES_PER_SEGMENT = 400
#: Number of uniform time-scaling passes (section 7: "two or three times").
SCALING_PASSES = 3
#: Consecutive waypoints closer than this are merged (a zero chord has no duration).
MIN_CHORD_M = 1e-9


class PlannerError(ValueError):
    """Invalid planner input (bad shape, fewer than two distinct waypoints, bad limits)."""


def solve_tridiagonal(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray,
                      rhs: np.ndarray) -> np.ndarray:
    """Solve a tridiagonal system (scipy.linalg.solve_banded, LAPACK's banded LU).

    Args:
        lower: (n,) sub-diagonal, lower[0] unused.
        diag: (n,) main diagonal.
        upper: (n,) super-diagonal, upper[n-1] unused.
        rhs: (n,) or (n, d) right-hand side (each column solved with the same matrix).

    Returns:
        (n,) or (n, d) solution.
    """
    from scipy.linalg import solve_banded  # noqa: PLC0415 (a plan is rare; a start stays fast)
    n = diag.shape[0]
    ab = np.zeros((3, n))
    ab[0, 1:] = upper[:n - 1]      # ab[u + i - j, j] = a[i, j] with u = l = 1
    ab[1] = diag
    ab[2, :n - 1] = lower[1:]
    return solve_banded((1, 1), ab, np.asarray(rhs, dtype=float))


def hocook_knot_velocities(waypoints: np.ndarray, durations_s: np.ndarray) -> np.ndarray:
    """Knot velocities V_1..V_m of the 4-3-...-3-4 spline (V_1 = V_m = 0).

    Args:
        waypoints: (m, d) waypoints X_1..X_m [m].
        durations_s: (m-1,) segment durations t_1..t_{m-1} [s], all > 0.

    Returns:
        (m, d) knot velocities [m/s].
    """
    x = np.asarray(waypoints, dtype=float)
    t = np.asarray(durations_s, dtype=float)
    m = x.shape[0]
    delta = np.diff(x, axis=0)
    vel = np.zeros_like(x)
    if m <= 2:
        return vel
    if m == 3:
        # Two quartics (MODEL_SPEC section 7, special case).
        vel[1] = (2.0 * (delta[0] / t[0] ** 2 + delta[1] / t[1] ** 2)
                  / (1.0 / t[0] + 1.0 / t[1]))
        return vel
    n = m - 2                       # interior knots, 0-based knot j = 1..m-2
    lower = np.zeros(n)
    diag = np.zeros(n)
    upper = np.zeros(n)
    rhs = np.zeros((n, x.shape[1]))
    # first interior knot (between the quartic segment 0 and the cubic segment 1)
    diag[0] = 3.0 / t[0] + 2.0 / t[1]
    upper[0] = 1.0 / t[1]
    rhs[0] = 6.0 * delta[0] / t[0] ** 2 + 3.0 * delta[1] / t[1] ** 2
    # middle knots between two cubics
    for i in range(1, n - 1):
        j = i + 1                   # 0-based knot index; segment before j-1, after j
        tb, ta = t[j - 1], t[j]
        lower[i] = ta
        diag[i] = 2.0 * (tb + ta)
        upper[i] = tb
        rhs[i] = 3.0 / (tb * ta) * (tb ** 2 * delta[j] + ta ** 2 * delta[j - 1])
    # last interior knot (between a cubic and the last quartic)
    lower[n - 1] = 1.0 / t[m - 3]
    diag[n - 1] = 2.0 / t[m - 3] + 3.0 / t[m - 2]
    rhs[n - 1] = 3.0 * delta[m - 3] / t[m - 3] ** 2 + 6.0 * delta[m - 2] / t[m - 2] ** 2
    vel[1:m - 1] = solve_tridiagonal(lower, diag, upper, rhs)
    return vel


def hocook_coefficients(waypoints: np.ndarray, durations_s: np.ndarray) -> np.ndarray:
    """Polynomial coefficients of every segment in its local time tau in [0, t_k].

    Args:
        waypoints: (m, d) waypoints [m], m >= 2.
        durations_s: (m-1,) segment durations [s].

    Returns:
        (m-1, 6, d) array c with S_k(tau) = sum_p c[k, p] tau^p (degree <= 5; only the
        m = 2 quintic uses p = 5).
    """
    x = np.asarray(waypoints, dtype=float)
    t = np.asarray(durations_s, dtype=float)
    m, dim = x.shape
    delta = np.diff(x, axis=0)
    coeffs = np.zeros((m - 1, 6, dim))
    if m == 2:
        tt = t[0]
        coeffs[0, 0] = x[0]
        coeffs[0, 3] = 10.0 * delta[0] / tt ** 3
        coeffs[0, 4] = -15.0 * delta[0] / tt ** 4
        coeffs[0, 5] = 6.0 * delta[0] / tt ** 5
        return coeffs
    vel = hocook_knot_velocities(x, t)
    # first segment: quartic from rest to V_2
    t1, d1, v2 = t[0], delta[0], vel[1]
    coeffs[0, 0] = x[0]
    coeffs[0, 3] = 4.0 * d1 / t1 ** 3 - v2 / t1 ** 2
    coeffs[0, 4] = -3.0 * d1 / t1 ** 4 + v2 / t1 ** 3
    # middle segments: cubics
    for k in range(1, m - 2):
        tk, dk, vk, vk1 = t[k], delta[k], vel[k], vel[k + 1]
        coeffs[k, 0] = x[k]
        coeffs[k, 1] = vk
        coeffs[k, 2] = 3.0 * dk / tk ** 2 - (2.0 * vk + vk1) / tk
        coeffs[k, 3] = -2.0 * dk / tk ** 3 + (vk + vk1) / tk ** 2
    # last segment: quartic from V_{m-1} to rest
    tl, dl, vl = t[m - 2], delta[m - 2], vel[m - 2]
    coeffs[m - 2, 0] = x[m - 2]
    coeffs[m - 2, 1] = vl
    coeffs[m - 2, 2] = 6.0 * dl / tl ** 2 - 3.0 * vl / tl
    coeffs[m - 2, 3] = -8.0 * dl / tl ** 3 + 3.0 * vl / tl ** 2
    coeffs[m - 2, 4] = 3.0 * dl / tl ** 4 - vl / tl ** 3
    return coeffs


def _poly_eval(coeffs: np.ndarray, tau: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate per-sample coefficient rows (n, 6, d) at tau (n,): position, velocity, accel."""
    tau = tau[:, None]
    c = coeffs
    pos = c[:, 5]
    vel = 5.0 * c[:, 5]
    acc = 20.0 * c[:, 5]
    for p in range(4, -1, -1):
        pos = pos * tau + c[:, p]
    for p in range(4, 0, -1):
        vel = vel * tau + p * c[:, p]
    for p in range(4, 1, -1):
        acc = acc * tau + p * (p - 1) * c[:, p]
    return pos, vel, acc


def polyline_deviation(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline through `vertices`.

    Args:
        points: (n, d) points [m].
        vertices: (m, d) polyline vertices [m].

    Returns:
        (n,) smallest distance to any leg [m].
    """
    p = np.asarray(points, dtype=float)
    v = np.asarray(vertices, dtype=float)
    a = v[:-1]
    ab = v[1:] - a
    len2 = np.maximum(np.einsum('ij,ij->i', ab, ab), 1e-300)
    ap = p[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum('nkd,kd->nk', ap, ab) / len2, 0.0, 1.0)
    closest = a[None] + s[..., None] * ab[None]
    return np.min(np.linalg.norm(p[:, None, :] - closest, axis=2), axis=1)


@dataclass(frozen=True, eq=False)
class HoCookTrajectory:
    """A planned 4-3-...-3-4 trajectory.

    Attributes:
        waypoints: (m, d) knots actually interpolated (after refinement) [m].
        original_waypoints: (m0, d) waypoints as requested (duplicates removed) [m].
        durations_s: (m-1,) segment durations after time scaling [s].
        times_s: (m,) knot times, times_s[0] = 0 [s].
        knot_velocities: (m, d) knot velocities [m/s].
        coefficients: (m-1, 6, d) local-time polynomial coefficients.
        peak_speed_m_s: largest |velocity| on the dense grid [m/s].
        peak_accel_m_s2: largest |acceleration| on the dense grid [m/s^2].
        time_scale: product of the scaling factors applied to the chord-length timing.
        refinement_rounds: refinement rounds that inserted points.
        workspace_rounds: rounds that inserted points to bring the path into the workspace.
        workspace_m: (d, 2) workspace box [[min, max] per axis] [m] the plan was checked
            against, or None (no limit).
    """

    waypoints: np.ndarray
    original_waypoints: np.ndarray
    durations_s: np.ndarray
    times_s: np.ndarray
    knot_velocities: np.ndarray
    coefficients: np.ndarray
    peak_speed_m_s: float
    peak_accel_m_s2: float
    time_scale: float
    refinement_rounds: int
    workspace_rounds: int = 0
    workspace_m: Optional[np.ndarray] = None

    @property
    def duration_s(self) -> float:
        """Total duration T_total [s]."""
        return float(self.times_s[-1])

    @property
    def dim(self) -> int:
        """Dimension d of the waypoints."""
        return int(self.waypoints.shape[1])

    def evaluate(self, t_s) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time(s) t_s.

        Before 0 the trajectory rests at the first waypoint, after T_total at the last.

        Args:
            t_s: scalar or (n,) times [s].

        Returns:
            (pos, vel, acc), each (d,) for a scalar t_s or (n, d) [m, m/s, m/s^2].
        """
        t_arr = np.asarray(t_s, dtype=float)
        scalar = t_arr.ndim == 0
        t_flat = np.atleast_1d(t_arr).ravel()
        t_clip = np.clip(t_flat, 0.0, self.duration_s)
        seg = np.searchsorted(self.times_s, t_clip, side='right') - 1
        seg = np.clip(seg, 0, self.coefficients.shape[0] - 1)
        tau = t_clip - self.times_s[seg]
        pos, vel, acc = _poly_eval(self.coefficients[seg], tau)
        outside = (t_flat < 0.0) | (t_flat > self.duration_s)
        if np.any(outside):
            vel[outside] = 0.0
            acc[outside] = 0.0
        if scalar:
            return pos[0], vel[0], acc[0]
        return pos, vel, acc

    def sample(self, dt_s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample the trajectory on the uniform grid k dt, k = 0..ceil(T_total / dt).

        The grid stays uniform (sample k is time k dt, as the LQT index needs); the last
        sample is at or just after T_total, where the trajectory rests at the last waypoint.

        Args:
            dt_s: sample period [s].

        Returns:
            (t (n,), pos (n, d), vel (n, d), acc (n, d)).
        """
        n = int(np.ceil(self.duration_s / dt_s - 1e-9)) + 1
        t = np.arange(n) * dt_s
        pos, vel, acc = self.evaluate(t)
        return t, pos, vel, acc

    def max_polyline_deviation(self, samples_per_segment: int = SAMPLES_PER_SEGMENT,
                               reference: Optional[np.ndarray] = None) -> float:
        """Largest distance of the trajectory from a polyline [m].

        Args:
            samples_per_segment: grid density.
            reference: (k, d) polyline; default the original (unrefined) waypoints.
        """
        grid = _dense_grid(self.times_s, samples_per_segment)
        pos, _, _ = self.evaluate(grid)
        ref = self.original_waypoints if reference is None else reference
        return float(np.max(polyline_deviation(pos, ref)))


def _dense_grid(times_s: np.ndarray, samples_per_segment: int) -> np.ndarray:
    tau = np.linspace(0.0, 1.0, samples_per_segment + 1)
    starts = times_s[:-1, None]
    lengths = np.diff(times_s)[:, None]
    return np.unique((starts + lengths * tau[None, :]).ravel())


def _build(x: np.ndarray, durations: np.ndarray, samples: int):
    times = np.concatenate(([0.0], np.cumsum(durations)))
    coeffs = hocook_coefficients(x, durations)
    tau01 = np.linspace(0.0, 1.0, samples + 1)
    seg = np.repeat(np.arange(durations.size), tau01.size)
    tau = (durations[:, None] * tau01[None, :]).ravel()
    _, vel, acc = _poly_eval(coeffs[seg], tau)
    v_peak = float(np.max(np.linalg.norm(vel, axis=1)))
    a_peak = float(np.max(np.linalg.norm(acc, axis=1)))
    return times, coeffs, v_peak, a_peak


def _timed_spline(x: np.ndarray, v_nom: float, v_max: float, a_max: float, samples: int):
    chords = np.linalg.norm(np.diff(x, axis=0), axis=1)
    durations = chords / v_nom
    scale_total = 1.0
    for _ in range(SCALING_PASSES):
        _, _, v_peak, a_peak = _build(x, durations, samples)
        kappa = max(v_peak / v_max, np.sqrt(a_peak / a_max))
        if kappa <= 0.0:
            break
        durations = durations * kappa
        scale_total *= kappa
    times, coeffs, v_peak, a_peak = _build(x, durations, samples)
    return durations, times, coeffs, v_peak, a_peak, scale_total


def _clean_waypoints(waypoints) -> np.ndarray:
    x = np.asarray(waypoints, dtype=float)
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise PlannerError(f'waypoints must have shape (m, d), got {x.shape}')
    if not np.all(np.isfinite(x)):
        raise PlannerError('waypoints contain NaN or Inf')
    keep = [0]
    for i in range(1, x.shape[0]):
        if np.linalg.norm(x[i] - x[keep[-1]]) > MIN_CHORD_M:
            keep.append(i)
    x = x[keep]
    if x.shape[0] < 2:
        raise PlannerError('need at least two distinct waypoints')
    return x


def workspace_bounds(limit, dim: int) -> np.ndarray:
    """Workspace box from a limit.

    Args:
        limit: a scalar L > 0 (|x_i| <= L on every axis, the Table 2 "max position") or a
            (dim, 2) array of [min, max] per axis [m].
        dim: number of axes.

    Returns:
        (dim, 2) box [m].

    Raises:
        PlannerError: on a non-finite, non-positive or empty box.
    """
    arr = np.asarray(limit, dtype=float)
    if arr.ndim == 0:
        if not (np.isfinite(arr) and arr > 0.0):
            raise PlannerError(f'workspace limit must be > 0, got {float(arr)}')
        box = np.tile([-float(arr), float(arr)], (dim, 1))
    else:
        box = arr.reshape(dim, 2) if arr.size == 2 * dim else None
        if box is None:
            raise PlannerError(f'workspace box must have shape ({dim}, 2), got {arr.shape}')
    if not (np.all(np.isfinite(box)) and np.all(box[:, 1] > box[:, 0])):
        raise PlannerError(f'workspace box must be finite with min < max, got {box.tolist()}')
    return box


def _outside_box(pos: np.ndarray, box: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    return np.any((pos < box[None, :, 0] - tol) | (pos > box[None, :, 1] + tol), axis=1)


def _box_text(box: np.ndarray) -> str:
    if np.allclose(box[:, 0], -box[:, 1]) and np.allclose(box[:, 1], box[0, 1]):
        return f'|x_i| <= {box[0, 1]:g} m'
    return ' x '.join(f'[{lo:g}, {hi:g}]' for lo, hi in box) + ' m'


def _with_midpoints(x: np.ndarray, segments) -> np.ndarray:
    bad = set(int(k) for k in segments)
    pts = []
    for k in range(x.shape[0] - 1):
        pts.append(x[k])
        if k in bad:
            pts.append(0.5 * (x[k] + x[k + 1]))
    pts.append(x[-1])
    return np.array(pts)


def plan_hocook(waypoints, v_nom: float = 1.0, v_max: float = 2.0, a_max: float = 0.5,
                refine_eps_m: Optional[float] = None,
                samples_per_segment: int = SAMPLES_PER_SEGMENT,
                workspace_limit_m=None) -> HoCookTrajectory:
    """Plan a modified Ho-Cook trajectory through the waypoints.

    Args:
        waypoints: (m, d) waypoints [m]; consecutive duplicates are dropped.
        v_nom: nominal speed of the chord-length timing t_k = |D_k| / v_nom [m/s].
        v_max: speed limit after time scaling [m/s] (Table 2: 2 m/s).
        a_max: acceleration limit after time scaling [m/s^2] ([PROP] 0.5).
        refine_eps_m: midpoint-refinement tolerance [m]; None disables it (paper default).
        samples_per_segment: dense-grid density for the peak search (>= 400).
        workspace_limit_m: None (no limit), a scalar L (|x_i| <= L on every axis: Table 2's
            5.25 m) or a (d, 2) box [m]. The waypoints must lie inside it; where the spline
            leaves it, chord midpoints are inserted into the offending segments (up to
            MAX_REFINEMENT_ROUNDS rounds, after the epsilon refinement).

    Returns:
        The planned HoCookTrajectory.

    Raises:
        PlannerError: on bad input, a waypoint outside the workspace, or a path that is still
            outside it after MAX_REFINEMENT_ROUNDS rounds (the message gives the peak).
    """
    x = _clean_waypoints(waypoints)
    box = None if workspace_limit_m is None else workspace_bounds(workspace_limit_m, x.shape[1])
    if box is not None:
        out = _outside_box(x, box)
        if np.any(out):
            i = int(np.argmax(out))
            raise PlannerError(f'waypoint {i} {x[i].tolist()} is outside the workspace '
                               f'{_box_text(box)}')
    for name, val in (('v_nom', v_nom), ('v_max', v_max), ('a_max', a_max)):
        if not (np.isfinite(val) and val > 0.0):
            raise PlannerError(f'{name} must be > 0, got {val}')
    if refine_eps_m is not None and not refine_eps_m > 0.0:
        raise PlannerError(f'refine_eps_m must be > 0 or None, got {refine_eps_m}')
    original = x.copy()
    rounds = 0
    while True:
        durations, times, coeffs, v_peak, a_peak, scale = _timed_spline(
            x, v_nom, v_max, a_max, samples_per_segment)
        if refine_eps_m is None or rounds >= MAX_REFINEMENT_ROUNDS:
            break
        t_mid = times[:-1] + 0.5 * durations
        seg = np.arange(durations.size)
        mid_pos, _, _ = _poly_eval(coeffs[seg], t_mid - times[:-1])
        chord_mid = 0.5 * (x[:-1] + x[1:])
        far = np.linalg.norm(mid_pos - chord_mid, axis=1) > refine_eps_m
        if not np.any(far):
            break
        new_pts = []
        for k in range(x.shape[0] - 1):
            new_pts.append(x[k])
            if far[k]:
                new_pts.append(chord_mid[k])
        new_pts.append(x[-1])
        x = np.array(new_pts)
        rounds += 1
    ws_rounds = 0
    while box is not None:
        grid = _dense_grid(times, samples_per_segment)
        seg = np.clip(np.searchsorted(times, grid, side='right') - 1, 0, durations.size - 1)
        pos, _, _ = _poly_eval(coeffs[seg], grid - times[seg])
        out = _outside_box(pos, box)
        if not np.any(out):
            break
        if ws_rounds >= MAX_REFINEMENT_ROUNDS:
            excess = np.maximum(box[None, :, 0] - pos, pos - box[None, :, 1]).max(axis=1)
            i = int(np.argmax(excess))
            raise PlannerError(
                f'the planned reference leaves the workspace {_box_text(box)} by '
                f'{excess[i]:.2f} m at {pos[i].round(2).tolist()} (t = {grid[i]:.1f} s) after '
                f'{ws_rounds} refinement rounds; add waypoints away from the edge')
        x = _with_midpoints(x, np.unique(seg[out]))
        ws_rounds += 1
        durations, times, coeffs, v_peak, a_peak, scale = _timed_spline(
            x, v_nom, v_max, a_max, samples_per_segment)
    vel = hocook_knot_velocities(x, durations)
    return HoCookTrajectory(
        waypoints=x, original_waypoints=original, durations_s=durations, times_s=times,
        knot_velocities=vel, coefficients=coeffs, peak_speed_m_s=v_peak,
        peak_accel_m_s2=a_peak, time_scale=scale, refinement_rounds=rounds,
        workspace_rounds=ws_rounds, workspace_m=box)


@dataclass(frozen=True, eq=False)
class PolylineReference:
    """The "ideal" straight-line reference of LQT* (constant speed, no dynamic limits).

    Attributes:
        waypoints: (m, d) vertices [m].
        times_s: (m,) arrival time at each vertex [s].
        speed_m_s: constant speed along the legs [m/s].
    """

    waypoints: np.ndarray
    times_s: np.ndarray
    speed_m_s: float

    @property
    def duration_s(self) -> float:
        """Total duration [s]."""
        return float(self.times_s[-1])

    def evaluate(self, t_s) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity (piecewise constant) and acceleration (zero) at t_s."""
        t_arr = np.asarray(t_s, dtype=float)
        scalar = t_arr.ndim == 0
        t_flat = np.atleast_1d(t_arr).ravel()
        pos = np.stack([np.interp(t_flat, self.times_s, self.waypoints[:, i])
                        for i in range(self.waypoints.shape[1])], axis=1)
        seg = np.clip(np.searchsorted(self.times_s, t_flat, side='right') - 1,
                      0, self.times_s.size - 2)
        legs = np.diff(self.waypoints, axis=0) / np.diff(self.times_s)[:, None]
        vel = legs[seg]
        vel[(t_flat < 0.0) | (t_flat >= self.duration_s)] = 0.0
        acc = np.zeros_like(pos)
        if scalar:
            return pos[0], vel[0], acc[0]
        return pos, vel, acc

    def sample(self, dt_s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Uniform samples (t, pos, vel, acc) at k dt, k = 0..ceil(T_total / dt)."""
        n = int(np.ceil(self.duration_s / dt_s - 1e-9)) + 1
        t = np.arange(n) * dt_s
        pos, vel, acc = self.evaluate(t)
        return t, pos, vel, acc


def straight_line_reference(waypoints, speed_m_s: float = 2.0) -> PolylineReference:
    """The LQT* reference: the waypoint polyline at constant speed (MODEL_SPEC 9.3).

    Args:
        waypoints: (m, d) vertices [m].
        speed_m_s: constant speed [m/s] ([PROP] the Table 2 limit, 2 m/s).

    Returns:
        PolylineReference; the square pattern at 2 m/s takes 7.5 s.
    """
    x = _clean_waypoints(waypoints)
    if not speed_m_s > 0.0:
        raise PlannerError(f'speed_m_s must be > 0, got {speed_m_s}')
    chords = np.linalg.norm(np.diff(x, axis=0), axis=1)
    times = np.concatenate(([0.0], np.cumsum(chords) / speed_m_s))
    return PolylineReference(waypoints=x, times_s=times, speed_m_s=float(speed_m_s))

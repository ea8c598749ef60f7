"""Text output of the bag tools: the tables ``quad-bag info`` and ``quad-bag metrics`` print.

- ``format_info``: a ``load.bag_info`` dict as a topic table (types, counts, rates, QoS);
- ``format_metrics``: a ``metrics.FlightMetrics`` as a segment table with its legend, the
  /diagnostics values, the waypoints reached and the state transitions.

A missing number (no such stream in the bag, not finite) is shown as ``-``.
"""
from __future__ import annotations

import math
from typing import Any

from quad_msgs_tools.bag.metrics import FlightMetrics, PER_SEGMENT
from quad_msgs_tools.topics import POSITION_REF, TRAJECTORY_REF

_REF_SHORT = {POSITION_REF: 'goal', TRAJECTORY_REF: 'traj', PER_SEGMENT: 'seg'}


def _f(v: float | None, fmt: str = '.3f', unit: str = '') -> str:
    return '-' if v is None or not math.isfinite(v) else f'{v:{fmt}}{unit}'


def format_info(info: dict[str, Any]) -> str:
    """A human-readable table of ``bag_info`` output."""
    lines = [f'bag:       {info["path"]}',
             f'storage:   {info["storage"]}   size: {info["size_bytes"] / 1e6:.2f} MB',
             f'messages:  {info["messages"]}',
             f'duration:  {info["duration_s"]:.3f} s   start: {info["start_ns"] * 1e-9:.3f} s']
    width = max([len(t) for t in info['topics']] + [5])
    lines.append(f'{"topic":<{width}}  {"type":<36} {"count":>8} {"rate [Hz]":>10}  qos')
    for topic, t in info['topics'].items():
        lines.append(f'{topic:<{width}}  {t["type"]:<36} {t["count"]:>8} '
                     f'{t["rate_hz"]:>10.2f}  {t["qos"]}')
    return '\n'.join(lines)


def format_metrics(m: FlightMetrics) -> str:
    """A human-readable table of ``flight_metrics`` output."""
    lines = [f'bag: {m.bag}', f'duration: {m.duration_s:.3f} s   namespace: {m.namespace}', '']
    head = (f'{"segment":<22} {"t0 [s]":>8} {"dur [s]":>8} {"ref":<5} {"rms [m]":>8} '
            f'{"max [m]":>8} {"path dev":>8} {"E_el [J]":>9} {"E_diag":>9} {"E_u":>9} '
            f'{"tilt sat":>8} {"mot sat":>8} {"v_xy max":>8}')
    lines += [head, '-' * len(head)]
    for name, s in [('(overall)', m.overall)] + [(s.mode, s) for s in m.segments]:
        ce, ms, tr = s.control_effort, s.motor_saturation, s.tracking
        pd = s.path_deviation.max_m if s.path_deviation else None
        ref = _REF_SHORT.get(tr.reference or POSITION_REF, '?')
        lines.append(
            f'{str(name)[:22]:<22} {s.t_start_s:>8.2f} {s.duration_s:>8.2f} '
            f'{ref:<5} {_f(tr.rms_m):>8} {_f(tr.max_m):>8} {_f(pd):>8} '
            f'{_f(s.electrical_energy_j, ".1f"):>9} '
            f'{_f(s.electrical_energy_diag_j, ".1f"):>9} '
            f'{_f(ce.e_u_deg2_s, ".1f"):>9} {_f(ce.tilt_saturated_s, ".2f", "s"):>8} '
            f'{_f(ms.any_s, ".2f", "s"):>8} {_f(s.peak_speed_xy_m_s, ".2f"):>8}')
    lines.append('')
    lines.append('rms/max: |odom - the segment\'s reference| (ref: goal = position_ref, '
                 'traj = trajectory_ref, the reference tracked in TRAJECTORY and FLY_BY_WIRE;')
    lines.append('  "-" where the bag has no trajectory_ref: recorded before it was published); '
                 'path dev: max distance from planned_path (TRAJECTORY);')
    lines.append('E_el: ∫max(V·I,0)dt from motor_cmd x rotor_state;')
    lines.append('E_diag: the plant\'s own energy counter (/diagnostics); E_u: ∫(u_x²+u_y²)dt '
                 '[deg²·s]; tilt sat: time at the tilt limit; mot sat: a voltage at 0 or U_max')
    windows = [('(overall)', m.overall)] + [(s.mode, s) for s in m.segments]
    if m.overall.estimation is not None:
        lines.append('rms/max above: the truth (ground_truth/odom) against the reference; the '
                     'estimate against the truth:')
        lines.append('')
        head = (f'{"segment":<22} {"pos rms":>8} {"pos max":>8} {"z max":>8} {"v rms":>8} '
                f'{"att rms":>8} {"att max":>8} {"pairs":>7}')
        lines += [head, '-' * len(head)]
        for name, s in windows:
            e = s.estimation
            lines.append(f'{str(name)[:22]:<22} {_f(e.position.rms_m, ".4f"):>8} '
                         f'{_f(e.position.max_m, ".4f"):>8} {_f(e.z.max_m, ".4f"):>8} '
                         f'{_f(e.velocity_rms_m_s, ".4f"):>8} '
                         f'{_f(e.attitude_rms_deg, ".3f"):>8} '
                         f'{_f(e.attitude_max_deg, ".3f"):>8} {e.n:>7}')
        lines.append('estimation: |odom - ground_truth/odom| at the same stamps: position [m], '
                     'world velocity [m/s], attitude [deg]')
    if m.diagnostics_energy:
        lines.append('')
        lines += [f'diagnostics {k}: {_f(v)}' for k, v in m.diagnostics_energy.items()]
    for k, wp in enumerate(m.waypoints):
        lines += ['', f'waypoints #{k} (sent at {wp.t_s:.2f} s, {wp.n} points):']
        for p in wp.points:
            w = ', '.join(f'{x:.2f}' for x in p.waypoint_m)
            lines.append(f'  {p.index:>3} ({w}): min dist {_f(p.min_dist_m)} m, '
                         f'xy {_f(p.min_dist_xy_m)} m at {_f(p.t_s, ".2f")} s')
    if m.transitions:
        lines += ['', 'transitions:']
        for tr in m.transitions:
            lines.append(f'  {tr.t_s:>9.3f} s  {tr.topic:<18} {tr.from_state} -> '
                         f'{tr.to_state}')
    return '\n'.join(lines)

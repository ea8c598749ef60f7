"""The design report and the command line (MODEL_SPEC 6.2-6.6: it prints what they derive).

:func:`format_design` writes a :class:`ControllerDesign` as text: the linear models, the angle
cascades with their step metrics, the height automaton with the predicted climb, the position
PDT1 with its linear and saturated predictions and its 10 % family.

Run ``python -m quad_control.core.design [--vehicle NAME|FILE]`` to print the design
(:func:`main`; also the ``design`` console script).
"""
from __future__ import annotations

import argparse
from dataclasses import asdict
import sys
from typing import Optional

from quad_control.core.design.layers import ControllerDesign, design_controllers


def format_design(d: ControllerDesign) -> str:
    """Human-readable report of a design."""
    lines = []
    m = d.models
    lines.append('linear models (from VehicleParams):')
    for k, v in asdict(m).items():
        if isinstance(v, dict):
            lines.append(f'  {k:28s} K {v["gain_rad_s2_per_v"]:.4g} rad/s^2/V, '
                         f'd {v["damping_per_s"]:.4g} 1/s, tau {v["time_constant_s"]:.4g} s, '
                         f'b {v["zero_gain_rad_s_per_v"]:.4g} rad/s/V ({v["source"]})')
        else:
            lines.append(f'  {k:28s} {v:.6g}')
    a = d.angle
    lines.append('angle layer (cascade P-P):')
    for name, kw, ka, met in (
            ('roll ', a.k_rate_roll_v_per_rad_s, a.k_angle_roll_per_s, d.roll_metrics),
            ('pitch', a.k_rate_pitch_v_per_rad_s, a.k_angle_pitch_per_s, d.pitch_metrics),
            ('yaw  ', a.k_rate_yaw_v_per_rad_s, a.k_angle_yaw_per_s, d.yaw_metrics)):
        lines.append(f'  {name}: K_w {kw:.4f} V/(rad/s)  K_a {ka:.4f} 1/s  -> '
                     f't_r {met.rise_time_s:.3f} s, OS {met.overshoot_pct:.2f} %, '
                     f't_s(2%) {met.settling_time_s:.3f} s')
    h = d.height
    lines.append('height automaton [V per rotor]:')
    lines.append(f'  u_H {h.hover_voltage_v:.4f} V; CHANGE K_p1 {h.k_p1_v_per_m:.2f}, '
                 f'sat {h.change_sat_v:.3f} V, K_dc {h.k_dc_v_per_m_s:.3f}')
    lines.append(f'  SETTLE K_p2 {h.k_p2_v_per_m:.3f}, K_i2 {h.k_i2_v_per_m_s:.3f}, '
                 f'K_d {h.k_d_v_per_m_s:.3f};  HOVER K_p3 {h.k_p3_v_per_m:.3f}, '
                 f'K_d3 {h.k_d3_v_per_m_s:.3f}')
    c = d.climb_prediction
    lines.append(f'  predicted {c.step_m:g} m climb: {" -> ".join(c.state_sequence)}, HOVER at '
                 f'{c.time_to_settle_s:.2f} s, overshoot {c.overshoot_m * 100:.1f} cm, '
                 f'peak climb rate {c.peak_climb_rate_m_s:.2f} m/s')
    p = d.position
    pp = d.position_prediction
    lines.append('position PDT1 (D on measurement):')
    lines.append(f'  K_P {p.k_p_rad_per_m:.4f} rad/m, T_D {p.t_d_s:.3f} s, T_F {p.t_f_s:.4f} s')
    lines.append(f'  linear: t_r {pp.linear.rise_time_s:.3f} s, '
                 f'OS {pp.linear.overshoot_pct:.2f} %, t_s(2%) {pp.linear.settling_time_s:.2f} s')
    lines.append(f'  saturated {pp.saturated_step_m:g} m step: '
                 f'OS {pp.saturated_overshoot_pct:.2f} %, '
                 f'v_max {pp.saturated_peak_speed_m_s:.2f} m/s')
    lines.append('  10 % family (T_D, K_P, saturated OS %): ' + ', '.join(
        f'({a_:.2f}, {b_:.4f}, {c_:.1f})' for a_, b_, c_ in pp.family))
    return '\n'.join(lines)


def main(argv: Optional[list] = None, prog: Optional[str] = None) -> int:
    """CLI: print the design derived from a vehicle file (prog: the name usage shows)."""
    from quad_plant.core.vehicle_file import load_vehicle, VehicleFileError  # noqa: PLC0415
    ap = argparse.ArgumentParser(prog=prog,
                                 description='Design layers 1-3 from the vehicle parameters.')
    ap.add_argument('--vehicle', default='os4',
                    help='a vehicle file: a name on the vehicle search path (os4, hummingbird, '
                         'os4_thesis, ...) or a path (default os4)')
    args = ap.parse_args(argv)
    try:
        vf = load_vehicle(args.vehicle)
    except VehicleFileError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    print(f'vehicle {vf.name} ({vf.path}, hash {vf.hash})')
    print(format_design(design_controllers(vf.params)))
    return 0


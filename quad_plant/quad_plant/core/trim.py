"""Hover trim, static propulsion characteristic and propulsion linearisation (MODEL_SPEC 4.2).

All functions use the converged isolated-rotor model of ``rotor.py`` in hover air (no wind,
out of ground effect, k_i = 1) and the DC motor of MODEL_SPEC 4.1 in steady state:
``eta r_g k_m (u - k_m r_g Omega) / R_a = Q(Omega)``.
"""
from dataclasses import dataclass
import math

import numpy as np

from . import layout as L
from .params import VehicleParams
from .roots import brentq     # scipy's brentq, bit for bit, without importing scipy
from .rotor import rotor_loads_pf

__all__ = ['HoverTrim', 'PropulsionLinearization', 'hover_trim', 'static_characteristic',
           'voltage_for_thrust', 'propulsion_linearization', 'steady_rotor']

_XTOL = 1e-12


@dataclass(frozen=True)
class HoverTrim:
    """Hover equilibrium, per rotor (OS4: 5.209 V, 202.9 rad/s, 1.649 A, 1.2993 N).

    Attributes:
        voltage_v: motor voltage u_H, V. omega_rad_s: rotor speed Omega_H, rad/s.
        current_a: motor current i_H, A. thrust_per_rotor_n: m g / 4, N.
        drag_torque_nm: Q at hover, N m. v_ind_m_s: hover induced velocity, m/s.
        power_w: electrical power per rotor u_H i_H, W.
    """

    voltage_v: float
    omega_rad_s: float
    current_a: float
    thrust_per_rotor_n: float
    drag_torque_nm: float = 0.0
    v_ind_m_s: float = 0.0
    power_w: float = 0.0


@dataclass(frozen=True)
class PropulsionLinearization:
    """Linearised motor + rotor around hover, per rotor unless stated (MODEL_SPEC 4.2).

    Attributes:
        thrust_gain_n_per_v: dT/du (OS4 0.419 N/V).
        drag_torque_gain_nm_per_v: dQ/du (OS4 9.96e-3 N m/V).
        speed_gain_rad_s_per_v: dOmega/du, steady state (OS4 32.7 rad/s/V).
        motor_time_constant_s: tau_m = J_r / (eta (k_m r_g)^2 / R_a + dQ/dOmega) (OS4 0.070 s).
        heave_damping_n_per_m_s: c_z = 4 (-dT/dV_c), all four rotors, Omega fixed (OS4 0.79).
        k_trq_nm_per_v: roll/pitch torque per differential volt u_alpha applied with the mixer
            signs of MODEL_SPEC 6.1: 4 (D / sqrt 2) dT/du for 'x', 2 D dT/du for '+'.
        hover_voltage_v: u_H, V.
        yaw_gain_nm_per_v: yaw torque per differential volt u_psi, 4 dQ/du.
        thrust_speed_gain_n_s_per_rad: dT/dOmega at hover.
        drag_speed_gain_nm_s_per_rad: dQ/dOmega at hover.
        hover_omega_rad_s: Omega_H.
    """

    thrust_gain_n_per_v: float
    drag_torque_gain_nm_per_v: float
    speed_gain_rad_s_per_v: float
    motor_time_constant_s: float
    heave_damping_n_per_m_s: float
    k_trq_nm_per_v: float
    hover_voltage_v: float
    yaw_gain_nm_per_v: float = 0.0
    thrust_speed_gain_n_s_per_rad: float = 0.0
    drag_speed_gain_nm_s_per_rad: float = 0.0
    hover_omega_rad_s: float = 0.0


def _loads(pf, omega, v_c=0.0, v_h=0.0):
    # converged (T, H, Q, R_m, v) of the isolated rotor
    v0 = 0.08 * omega * pf[L.RADIUS]      # hover-like inflow ratio as the start
    return rotor_loads_pf(pf, float(omega), float(v_c), float(v_h), v0, True, 200, 1e-14)[:5]


def _motor_residual(pf, omega, u):
    kemf = pf[L.KM] * pf[L.GEAR]
    torque = pf[L.ETA] * pf[L.GEAR] * pf[L.KM] * (u - kemf * omega) / pf[L.R_ARM]
    return torque - _loads(pf, omega)[2]


def steady_rotor(params: VehicleParams, u_v: float) -> tuple[float, float, float]:
    """Steady rotor speed, thrust and current at a constant voltage in hover air.

    Returns:
        (omega_rad_s, thrust_n, current_a).
    """
    pf = L.pack_parameters(params)
    u = float(min(max(u_v, 0.0), params.u_max_v))
    kemf = params.back_emf_v_s_per_rad
    om_noload = u / kemf
    if om_noload <= 2.0:
        return om_noload, 0.0, 0.0
    om = brentq(lambda w: _motor_residual(pf, w, u), 0.0, om_noload, xtol=_XTOL, rtol=1e-15)
    t = _loads(pf, om)[0]
    return float(om), float(t), float((u - kemf * om) / params.motor_resistance_ohm)


def static_characteristic(params: VehicleParams, u_v) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state propulsion characteristic in hover air (MODEL_SPEC 4.2 table).

    Args:
        params: vehicle parameters.
        u_v: voltage(s), V, scalar or array (clamped to [0, U_max]).

    Returns:
        (omega_rad_s, thrust_n) arrays with the shape of u_v.
    """
    u = np.asarray(u_v, dtype=float)
    om = np.empty(u.shape)
    t = np.empty(u.shape)
    for idx, ui in np.ndenumerate(u):
        om[idx], t[idx], _ = steady_rotor(params, float(ui))
    return om, t


def _omega_for_thrust(pf, thrust_n):
    hi = 100.0
    while _loads(pf, hi)[0] < thrust_n:
        hi *= 2.0
        if hi > 1e6:
            raise ValueError(f'thrust_n: {thrust_n!r} N is out of reach of the rotor')
    return brentq(lambda w: _loads(pf, w)[0] - thrust_n, 2.0, hi, xtol=_XTOL, rtol=1e-15)


def voltage_for_thrust(params: VehicleParams, thrust_n):
    """Inverse static characteristic: steady voltage giving a rotor thrust in hover air.

    Args:
        thrust_n: per-rotor thrust(s), N (scalar or array). Values <= 0 give 0 V.

    Returns:
        voltage(s) in V, same shape; NOT clamped to U_max (compare with params.u_max_v).
    """
    pf = L.pack_parameters(params)
    tt = np.asarray(thrust_n, dtype=float)
    out = np.empty(tt.shape)
    kemf = params.back_emf_v_s_per_rad
    ktq = params.gear_efficiency * kemf
    for idx, ti in np.ndenumerate(tt):
        if ti <= 0.0:
            out[idx] = 0.0
            continue
        om = _omega_for_thrust(pf, ti)
        q = _loads(pf, om)[2]
        out[idx] = kemf * om + params.motor_resistance_ohm * q / ktq
    return float(out) if out.ndim == 0 else out


def hover_trim(params: VehicleParams) -> HoverTrim:
    """Hover equilibrium: 4 T(Omega_H) = m g out of ground effect, motor in steady state.

    Returns:
        HoverTrim (per-rotor values).
    """
    pf = L.pack_parameters(params)
    t_h = params.weight_n / 4.0
    om = _omega_for_thrust(pf, t_h)
    _, _, q, _, v = _loads(pf, om)
    kemf = params.back_emf_v_s_per_rad
    i = q / (params.gear_efficiency * kemf)
    u = kemf * om + params.motor_resistance_ohm * i
    return HoverTrim(voltage_v=float(u), omega_rad_s=float(om), current_a=float(i),
                     thrust_per_rotor_n=float(t_h), drag_torque_nm=float(q), v_ind_m_s=float(v),
                     power_w=float(u * i))


def propulsion_linearization(params: VehicleParams) -> PropulsionLinearization:
    """Numerical linearisation of motor + rotor around hover (central differences).

    Returns:
        PropulsionLinearization (see its attributes).
    """
    pf = L.pack_parameters(params)
    trim = hover_trim(params)
    om = trim.omega_rad_s
    d_om = 1e-4 * om
    tp, _, qp, _, _ = _loads(pf, om + d_om)
    tm, _, qm, _, _ = _loads(pf, om - d_om)
    dt_dom = (tp - tm) / (2.0 * d_om)
    dq_dom = (qp - qm) / (2.0 * d_om)
    d_vc = 1e-4
    dt_dvc = (_loads(pf, om, d_vc)[0] - _loads(pf, om, -d_vc)[0]) / (2.0 * d_vc)
    kemf = params.back_emf_v_s_per_rad
    ktq = params.gear_efficiency * kemf
    r_a = params.motor_resistance_ohm
    stiffness = ktq * kemf / r_a + dq_dom          # N m s/rad, d(load - drive)/dOmega
    speed_gain = (ktq / r_a) / stiffness
    tau = params.rotor_inertia_kg_m2 / stiffness
    dt_du = dt_dom * speed_gain
    dq_du = dq_dom * speed_gain
    if params.configuration == 'x':
        k_trq = 4.0 * params.arm_length_m / math.sqrt(2.0) * dt_du
    else:
        k_trq = 2.0 * params.arm_length_m * dt_du
    dt_du, dq_du, speed_gain, tau = float(dt_du), float(dq_du), float(speed_gain), float(tau)
    dt_dom, dq_dom, dt_dvc, k_trq = float(dt_dom), float(dq_dom), float(dt_dvc), float(k_trq)
    return PropulsionLinearization(
        thrust_gain_n_per_v=dt_du, drag_torque_gain_nm_per_v=dq_du,
        speed_gain_rad_s_per_v=speed_gain, motor_time_constant_s=tau,
        heave_damping_n_per_m_s=-4.0 * dt_dvc, k_trq_nm_per_v=k_trq,
        hover_voltage_v=trim.voltage_v, yaw_gain_nm_per_v=4.0 * dq_du,
        thrust_speed_gain_n_s_per_rad=dt_dom, drag_speed_gain_nm_s_per_rad=dq_dom,
        hover_omega_rad_s=om)

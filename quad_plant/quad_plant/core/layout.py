"""Flat float64 parameter vector shared by the numpy reference and the numba kernel.

``pack_parameters`` turns (VehicleParams, Effects, rotor scale, wind) into one ``(N_PF,)`` array so
that the compiled step takes plain arrays only. The index constants below are the only definition
of that layout.
"""
import math

import numpy as np

from .params import Effects, VehicleParams

__all__ = ['N_PF', 'pack_parameters', 'rotor_geometry']

MASS = 0
IXX = 1
IYY = 2
IZZ = 3
RADIUS = 4
SIGMA_A = 5          # solidity * lift slope
THETA0 = 6
THETA_TW = 7
LIFT_SLOPE = 8
CD_PROFILE = 9
RHO = 10
DISK_AREA = 11
BODY_CDA = 12        # C_D * A_c, m^2
J_ROTOR = 13
KM = 14
R_ARM = 15
GEAR = 16
ETA = 17
U_MAX = 18
GRAVITY = 19
ROTOR_POS = 20       # 12 values: r_i (body, m), row-major (4, 3)
SPIN = 32            # 4 values: s_i
K_SCALE = 36         # 4 values: thrust scale k_i
WIND = 40            # 3 values: wind, world ENU, m/s
FLAG_GROUND = 43
FLAG_DESCENT = 44
FLAG_BODY_DRAG = 45
FLAG_HUB = 46
FLAG_ROLLING = 47
FLAG_GYRO = 48
N_INFLOW_ITER = 49   # damped fixed-point iterations per RK4 stage
N_PF = 50

SPIN_DIRECTIONS = (1.0, -1.0, 1.0, -1.0)   # MODEL_SPEC 1: +1 CCW seen from above


def rotor_geometry(params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Rotor hub positions and spin directions (MODEL_SPEC 1).

    'x': 1 front-left (+a, +a, -h), 2 front-right (+a, -a, -h), 3 rear-right (-a, -a, -h),
    4 rear-left (-a, +a, -h), a = D / sqrt(2). '+': 1 front (+D, 0), 2 left (0, +D),
    3 rear (-D, 0), 4 right (0, -D). Spins s = (+1, -1, +1, -1) in both.

    Returns:
        positions_b_m (4, 3) in body FLU, spins (4,).
    """
    d = params.arm_length_m
    h = params.rotor_height_m
    if params.configuration == 'x':
        a = d / math.sqrt(2.0)
        pos = np.array([[a, a, -h], [a, -a, -h], [-a, -a, -h], [-a, a, -h]])
    else:
        pos = np.array([[d, 0.0, -h], [0.0, d, -h], [-d, 0.0, -h], [0.0, -d, -h]])
    return pos, np.array(SPIN_DIRECTIONS)


def pack_parameters(params: VehicleParams, effects: Effects = Effects(),
                    rotor_scale=(1.0, 1.0, 1.0, 1.0), wind_w_m_s=(0.0, 0.0, 0.0),
                    n_inflow_iter: int = 1) -> np.ndarray:
    """Pack everything the step needs into one float64 vector of shape (N_PF,).

    Args:
        params: vehicle parameters.
        effects: effect switches.
        rotor_scale: (4,) thrust scale k_i (MODEL_SPEC 4.3), finite and > 0.
        wind_w_m_s: (3,) constant wind, world ENU, m/s.
        n_inflow_iter: damped fixed-point iterations of the inflow per RK4 stage (>= 1).
    """
    k = np.asarray(rotor_scale, dtype=float).reshape(-1)
    w = np.asarray(wind_w_m_s, dtype=float).reshape(-1)
    if k.shape != (4,) or not np.all(np.isfinite(k)) or np.any(k <= 0.0):
        raise ValueError(f'rotor_scale: need 4 finite values > 0, got {rotor_scale!r}')
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ValueError(f'wind_w_m_s: need 3 finite values, got {wind_w_m_s!r}')
    if int(n_inflow_iter) < 1:
        raise ValueError(f'n_inflow_iter: must be >= 1, got {n_inflow_iter!r}')
    pf = np.zeros(N_PF)
    pf[MASS] = params.mass_kg
    pf[IXX] = params.inertia_xx_kg_m2
    pf[IYY] = params.inertia_yy_kg_m2
    pf[IZZ] = params.inertia_zz_kg_m2
    pf[RADIUS] = params.rotor_radius_m
    pf[SIGMA_A] = params.solidity * params.lift_slope_per_rad
    pf[THETA0] = params.theta0_rad
    pf[THETA_TW] = params.theta_tw_rad
    pf[LIFT_SLOPE] = params.lift_slope_per_rad
    pf[CD_PROFILE] = params.profile_drag_coeff
    pf[RHO] = params.air_density_kg_m3
    pf[DISK_AREA] = params.disk_area_m2
    pf[BODY_CDA] = params.body_drag_coeff * params.body_area_m2
    pf[J_ROTOR] = params.rotor_inertia_kg_m2
    pf[KM] = params.motor_km_nm_per_a
    pf[R_ARM] = params.motor_resistance_ohm
    pf[GEAR] = params.gear_ratio
    pf[ETA] = params.gear_efficiency
    pf[U_MAX] = params.u_max_v
    pf[GRAVITY] = params.gravity_m_s2
    pos, spin = rotor_geometry(params)
    pf[ROTOR_POS:ROTOR_POS + 12] = pos.reshape(-1)
    pf[SPIN:SPIN + 4] = spin
    pf[K_SCALE:K_SCALE + 4] = k
    pf[WIND:WIND + 3] = w
    pf[FLAG_GROUND] = float(effects.ground_effect)
    pf[FLAG_DESCENT] = float(effects.descent_effects)
    pf[FLAG_BODY_DRAG] = float(effects.body_drag)
    pf[FLAG_HUB] = float(effects.hub_forces)
    pf[FLAG_ROLLING] = float(effects.rolling_moments)
    pf[FLAG_GYRO] = float(effects.gyroscopic)
    pf[N_INFLOW_ITER] = float(int(n_inflow_iter))
    return pf

# Auxiliary outputs written by the derivative evaluation (both backends), shape (N_AUX,).
AUX_THRUST = 0        # 4: k_i k_GE T_i, N (along +z_B)
AUX_HUB = 4           # 4: H_i, N
AUX_DRAG_TORQUE = 8   # 4: Q_i, N m
AUX_ROLLING = 12      # 4: R_m,i, N m
AUX_CURRENT = 16      # 4: i_i, A
AUX_POWER = 20        # 4: max(u_i i_i, 0), W
AUX_KGE = 24          # 4: ground-effect factor
AUX_VIND = 28         # 4: induced velocity, m/s
AUX_OMEGA_DOT = 32    # 4: rotor acceleration, rad/s^2
AUX_VC = 36           # 4: axial relative velocity, m/s
AUX_VH = 40           # 4: in-plane relative speed, m/s
AUX_FORCE_B = 44      # 3: total aerodynamic force (rotors + body drag), body, N
AUX_TORQUE_B = 47     # 3: total external torque incl. rotor gyroscopic terms, body, N m
AUX_SPEC_FORCE_B = 50  # 3: specific force (incl. ground reaction), body, m/s^2
AUX_CONTACT_N = 53    # 1: ground normal force, world z, N
N_AUX = 54

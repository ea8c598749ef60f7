"""Flat plant state vector layout (the attitude helpers live in :mod:`.rotation`).

State vector ``x`` (shape ``(25,)``, float64), the single place where the layout is defined:

=========== ======= ==========================================================================
slice       index   content
=========== ======= ==========================================================================
POS         0:3     position of the CoG, world ENU, m
VEL         3:6     velocity of the CoG, world ENU, m/s
QUAT        6:10    unit quaternion [w, x, y, z], rotates body FLU -> world ENU
OMEGA_B     10:13   body angular rate, body FLU, rad/s
ROTOR_SPEED 13:17   rotor speeds Omega_1..4, rad/s (>= 0), rotors numbered as MODEL_SPEC 1
ENERGY      17:21   electrical energy drawn per rotor, integral of max(u i, 0) dt, J
V_IND       21:25   induced velocity per rotor, m/s (down through the disk; warm start of the
                    inflow solve, updated after every step, not integrated)
=========== ======= ==========================================================================
"""
from .rotation import (euler_rate_jacobian, euler_zyx, quat_conjugate,  # noqa: F401
                       quat_from_euler, quat_multiply, quat_normalize, quat_rotate,
                       rotation_matrix)

__all__ = ['N_STATE', 'POS', 'VEL', 'QUAT', 'OMEGA_B', 'ROTOR_SPEED', 'ENERGY', 'V_IND',
           'rotation_matrix', 'euler_zyx', 'quat_from_euler', 'quat_multiply', 'quat_conjugate',
           'quat_normalize', 'quat_rotate', 'euler_rate_jacobian']

N_STATE = 25
POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
OMEGA_B = slice(10, 13)
ROTOR_SPEED = slice(13, 17)
ENERGY = slice(17, 21)
V_IND = slice(21, 25)

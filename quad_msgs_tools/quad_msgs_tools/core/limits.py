"""The paper's Table 2 tilt limit: one definition.

``TILT_LIMIT_DEG`` is the roll/pitch reference clamp of the position and navigation layers (the
paper's Table 2: 8 deg). The angle layer's clamp, fly-by-wire, the LQT design (Bryson's rule),
the sweep and bag metrics and the experiments all take it from here. (Gravity has one
definition too: the vehicle's, quad_plant.core.params.VehicleParams.gravity_m_s2.)

Pure Python; never imports ROS.
"""
TILT_LIMIT_DEG = 8.0      # [deg] roll/pitch reference clamp, paper Table 2 [SRC MODEL_SPEC 6.6]

__all__ = ['TILT_LIMIT_DEG']

"""Gain design for layers 1-3 from the vehicle parameters (MODEL_SPEC 6.2-6.6).

Every gain is computed from :class:`quad_plant.core.params.VehicleParams` through
``quad_plant.core.trim.propulsion_linearization`` and ``hover_trim``; nothing is hand-typed except
the design *targets* (:class:`DesignTargets`: rise time, overshoot, ITAE frequencies, thresholds).

One module per job:

- :mod:`.models`: the plant models the design works on (MODEL_SPEC 4.2, 6.2, 6.3): the
  per-axis rate models, identified on the nonlinear plant (:func:`identify_axis`), and the
  linearisation (:func:`linear_models`);
- :mod:`.loops`: the closed loops (angle cascade, position PDT1, the ZOH plant of the saturated
  step) and their step metrics: :func:`smooth_metrics` inside the solvers, :func:`step_info` for
  every reported rise time, overshoot and settling time (MODEL_SPEC 6.2, 6.6);
- :mod:`.layers`: the per-layer designs (angle, yaw, height, position), :class:`DesignTargets`
  and the result types, :func:`design_controllers` and :func:`cached_design` (MODEL_SPEC 6.2-6.6);
- :mod:`.report`: the report text and the CLI.

scipy and python-control are imported only when a design is derived: importing this package (a
start that finds its design in the cache) never pays their import.

Run ``python -m quad_control.core.design [--vehicle NAME|FILE]`` to print the design.
"""
from quad_control.core.design.layers import (
    ClimbPrediction, ControllerDesign, DesignTargets, PositionPrediction, cached_design,
    design_angle, design_cascade, design_controllers, design_height, design_position,
    predict_climb, simulate_saturated_step)
from quad_control.core.design.loops import (
    StepMetrics, angle_closed_loop, angle_closed_loop_tf, position_closed_loop,
    position_discrete_plant, position_plant, smooth_metrics, step_info, step_response, zoh)
from quad_control.core.design.models import (
    AxisModel, LinearModels, identify_axis, linear_models, plant_damping)
from quad_control.core.design.report import format_design, main

__all__ = [
    'AxisModel', 'ClimbPrediction', 'ControllerDesign', 'DesignTargets', 'LinearModels',
    'PositionPrediction', 'StepMetrics', 'angle_closed_loop', 'angle_closed_loop_tf',
    'cached_design', 'design_angle', 'design_cascade', 'design_controllers', 'design_height',
    'design_position', 'format_design', 'identify_axis', 'linear_models', 'main',
    'plant_damping', 'position_closed_loop', 'position_discrete_plant', 'position_plant',
    'predict_climb', 'simulate_saturated_step', 'smooth_metrics', 'step_info', 'step_response',
    'zoh',
]

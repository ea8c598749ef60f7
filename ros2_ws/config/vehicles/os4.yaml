# OS4 (EPFL, Bouabdallah): the recommended set of MODEL_SPEC section 5 (hover at u_H = 5.209 V).
# Every VehicleParams field: value (SI), unit, source tag ([SRC] public source, [DER] derived,
# [PROP] proposed; MODEL_SPEC.md). Validated by quad_plant.core.vehicle_file.
name: os4
fields:
  mass_kg: {value: 0.53, unit: 'kg', source: '[SRC OS4 glob.m]'}
  arm_length_m: {value: 0.232, unit: 'm', source: '[SRC OS4 glob.m]'}
  inertia_xx_kg_m2: {value: 0.006228, unit: 'kg m^2', source: '[SRC OS4 glob.m]'}
  inertia_yy_kg_m2: {value: 0.006228, unit: 'kg m^2', source: '[SRC OS4 glob.m]'}
  inertia_zz_kg_m2: {value: 0.01121, unit: 'kg m^2', source: '[SRC OS4 glob.m]'}
  n_blades: {value: 2, unit: '-', source: '[SRC OS4 glob.m]'}
  rotor_radius_m: {value: 0.15, unit: 'm', source: '[SRC OS4 glob.m]'}
  chord_m: {value: 0.0394, unit: 'm', source: '[SRC OS4 glob.m]'}
  theta0_rad: {value: 0.2618, unit: 'rad', source: '[SRC OS4 glob.m] 15 deg'}
  theta_tw_rad: {value: 0.045, unit: 'rad', source: '[SRC OS4 glob.m] washout'}
  lift_slope_per_rad: {value: 5.7, unit: '1/rad', source: '[SRC OS4 glob.m]'}
  profile_drag_coeff: {value: 0.052, unit: '-', source: '[SRC OS4 glob.m]'}
  air_density_kg_m3: {value: 1.293, unit: 'kg/m^3', source: '[SRC OS4 glob.m]'}
  body_drag_coeff: {value: 1.32, unit: '-', source: '[SRC OS4 glob.m]'}
  body_area_m2: {value: 0.005, unit: 'm^2', source: '[SRC OS4 glob.m]'}
  rotor_inertia_kg_m2: {value: 6.64e-05, unit: 'kg m^2', source: '[SRC OS4] prop + reflected motor, MODEL_SPEC 4.1'}
  motor_km_nm_per_a: {value: 0.0052, unit: 'N m/A', source: '[SRC OS4 code]'}
  motor_resistance_ohm: {value: 0.6, unit: 'Ohm', source: '[SRC OS4 code]'}
  gear_ratio: {value: 4.0, unit: '-', source: '[SRC OS4 code]'}
  gear_efficiency: {value: 0.9, unit: '-', source: '[SRC OS4 code]'}
  u_max_v: {value: 12.0, unit: 'V', source: '[PROP MODEL_SPEC 4.1]'}
  rotor_height_m: {value: 0.0, unit: 'm', source: '[SRC OS4 code: more stable with h = 0]'}
  gravity_m_s2: {value: 9.806, unit: 'm/s^2', source: '[SRC MODEL_SPEC 1]'}
  configuration: {value: 'x', unit: '-', source: '[DER MODEL_SPEC 1: the x layout makes 5.3 true]'}

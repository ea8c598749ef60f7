# AscTec Hummingbird (RotorPy values), blade-element inputs proposed: MODEL_SPEC section 5.
# Every VehicleParams field: value (SI), unit, source tag ([SRC] public source, [DER] derived,
# [PROP] proposed; MODEL_SPEC.md). Validated by quad_plant.core.vehicle_file.
name: hummingbird
fields:
  mass_kg: {value: 0.5, unit: 'kg', source: '[SRC RotorPy hummingbird_params.py]'}
  arm_length_m: {value: 0.17, unit: 'm', source: '[SRC RotorPy]'}
  inertia_xx_kg_m2: {value: 0.00365, unit: 'kg m^2', source: '[SRC RotorPy]'}
  inertia_yy_kg_m2: {value: 0.00368, unit: 'kg m^2', source: '[SRC RotorPy]'}
  inertia_zz_kg_m2: {value: 0.00703, unit: 'kg m^2', source: '[SRC RotorPy]'}
  n_blades: {value: 2, unit: '-', source: '[PROP]'}
  rotor_radius_m: {value: 0.1, unit: 'm', source: '[SRC RotorPy]'}
  chord_m: {value: 0.015707963267948967, unit: 'm', source: '[PROP MODEL_SPEC 5] sigma = 0.1: c = sigma pi R / N'}
  theta0_rad: {value: 0.30229, unit: 'rad', source: '[PROP] back-solved: BET+Glauert hover thrust at Omega_H = k_T Omega_H^2 (RotorPy k_T 5.57e-6)'}
  theta_tw_rad: {value: 0.045, unit: 'rad', source: '[PROP] as OS4'}
  lift_slope_per_rad: {value: 5.7, unit: '1/rad', source: '[PROP MODEL_SPEC 5]'}
  profile_drag_coeff: {value: 0.05, unit: '-', source: '[PROP MODEL_SPEC 5]'}
  air_density_kg_m3: {value: 1.293, unit: 'kg/m^3', source: '[as OS4]'}
  body_drag_coeff: {value: 1.0, unit: '-', source: '[PROP] with A_c 0.005: c_D ~ 3e-3 N/(m/s)^2'}
  body_area_m2: {value: 0.005, unit: 'm^2', source: '[PROP]'}
  rotor_inertia_kg_m2: {value: 3.0e-06, unit: 'kg m^2', source: '[PROP] gives tau_m ~ 5.6 ms (RotorPy 5 ms)'}
  motor_km_nm_per_a: {value: 0.012, unit: 'N m/A', source: '[PROP] Kv ~ 800 rpm/V'}
  motor_resistance_ohm: {value: 0.3, unit: 'Ohm', source: '[PROP]'}
  gear_ratio: {value: 1.0, unit: '-', source: '[PROP] direct drive'}
  gear_efficiency: {value: 1.0, unit: '-', source: '[PROP]'}
  u_max_v: {value: 12.0, unit: 'V', source: '[PROP] 3S'}
  rotor_height_m: {value: 0.0, unit: 'm', source: '[PROP]'}
  gravity_m_s2: {value: 9.806, unit: 'm/s^2', source: '[SRC MODEL_SPEC 1]'}
  configuration: {value: 'x', unit: '-', source: '[SRC RotorPy] x layout'}

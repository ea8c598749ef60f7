# The OS4 thesis variant of MODEL_SPEC section 5 (Bouabdallah's thesis p. 144: m 0.65 kg, I 7.5e-3 /
# 7.5e-3 / 1.3e-2 kg m^2, D 0.23 m): the same rotors and motors as os4.yaml, a heavier body.
# "Using it requires re-deriving u_H and the gains": the graph and the batch twin do that from this
# file (the design is derived from whatever vehicle file they are given).
name: os4_thesis
base: os4.yaml
fields:
  mass_kg: {value: 0.65, unit: kg, source: '[SRC OS4 thesis p.144 via EwingKang OS4dynamics_01_init.m]'}
  inertia_xx_kg_m2: {value: 7.5e-3, unit: 'kg m^2', source: '[SRC OS4 thesis p.144]'}
  inertia_yy_kg_m2: {value: 7.5e-3, unit: 'kg m^2', source: '[SRC OS4 thesis p.144]'}
  inertia_zz_kg_m2: {value: 1.3e-2, unit: 'kg m^2', source: '[SRC OS4 thesis p.144]'}
  arm_length_m: {value: 0.23, unit: m, source: '[SRC OS4 thesis p.144]'}

description: >-
  Well A (Aarsnes & Shor 2018; DrillPyze examples/well_a_controllers.py): bit at 2,500 m MD, 230 m BHA of
  5.75 in x 2.8125 in collars under 5 in x 4.276 in pipe; reduced shear moduli absorb the tool joints.
  The survey (vertical to 1,500 m, 60 deg by 2,100 m) and its side friction are not modelled here yet.
name: well_a
top_drive: {inertia: 2900.0, viscous_damping: 0.0}
sections:
  - {kind: drill_pipe, length: 2270.0, outer_diameter: 0.127, inner_diameter: 0.1086,
     shear_modulus: 61.0e9, density: 7850.0}
  - {kind: collar, length: 230.0, outer_diameter: 0.14605, inner_diameter: 0.0714375,
     shear_modulus: 67.0e9, density: 7850.0}
bit: {radius: 0.108, inertia: 0.0}
element_length: 10.0
damping: {ratio: 0.02}
bit_rock:
  static_friction_coefficient: 0.3
  coulomb_friction_coefficient: 0.195
  friction_decay_rate: 0.9
  friction_velocity: 1.5
  weight_on_bit: 100000.0

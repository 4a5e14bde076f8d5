description: >-
  Well A (Aarsnes & Shor 2018; DrillPyze examples/well_a_controllers.py): bit at 2,500 m MD, 230 m BHA of
  5.75 in x 2.8125 in collars under 5 in x 4.276 in pipe; reduced shear moduli absorb the tool joints.
  Vertical to 1,500 m, builds to 60 deg by 2,100 m, holds to the bit; side friction of the open
  8.5 in hole (DrillPyze mu_s / mu_k = 0.45 / 0.25) on the buoyed weight in 1,200 kg/m3 mud.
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
survey:                       # [measured depth m, inclination deg]; linear in between
  - [0.0, 0.0]
  - [1500.0, 0.0]
  - [2100.0, 60.0]
  - [2500.0, 60.0]
side_friction: {static_coefficient: 0.45, kinetic_coefficient: 0.25, mud_density: 1200.0,
                regularisation_speed: 0.05, stribeck_speed: 1.0}
bit_rock:
  static_friction_coefficient: 0.3
  coulomb_friction_coefficient: 0.195
  friction_decay_rate: 0.9
  friction_velocity: 1.5
  weight_on_bit: 100000.0

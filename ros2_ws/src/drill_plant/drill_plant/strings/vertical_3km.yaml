description: "Vertical 3 km: 2,800 m of 5 in drill pipe over 200 m of 6.75 in collars (FIELD.md, DrillPyze-like)"
name: vertical_3km
top_drive: {inertia: 2900.0, viscous_damping: 0.0}   # measured top drive (Aarsnes & Shor; NORCE default)
sections:                                             # top to bottom
  - {kind: drill_pipe, length: 2800.0, outer_diameter: 0.127, inner_diameter: 0.1086,
     shear_modulus: 79.3e9, density: 7850.0}
  - {kind: collar, length: 200.0, outer_diameter: 0.1715, inner_diameter: 0.0714,
     shear_modulus: 79.3e9, density: 7850.0}
bit: {radius: 0.108, inertia: 0.0}                    # 8.5 in bit
element_length: 10.0
damping: {ratio: 0.02}                                # fluid damping, first mode (DrillPyze: 1.1-3.7 %)
bit_rock:                                             # Eq. (2) at field values (Aarsnes & Shor)
  static_friction_coefficient: 0.3
  coulomb_friction_coefficient: 0.195                 # dynamic / static = 0.65
  friction_decay_rate: 0.9
  friction_velocity: 1.5                              # [rad/s]
  weight_on_bit: 100000.0                             # [N]

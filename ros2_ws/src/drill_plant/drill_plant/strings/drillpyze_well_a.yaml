description: >-
  DrillPyze's Well A as its examples/well_a_controllers.py and test run it (after Aarsnes & Shor 2018):
  bit at 2,500 m MD, 230 m of 5.75 in x 2.8125 in collars under 5 in x 4.276 in pipe, steel G = 79.3 GPa
  (no reduced moduli), DrillPyze's top-drive inertia 2,000 kg m2 and torsional damping rate k_t = 0.1 1/s.
  Vertical to 1,500 m, builds to 60 deg by 2,100 m; open 8.5 in hole below the 1,000 m shoe with
  mu_s / mu_k = 0.45 / 0.25 switching at about 1 rad/s (the cased 0.40 / 0.22 above it act on the vertical
  part, where the soft-string normal force is zero, so they are left out). Off bottom: no WOB.
name: drillpyze_well_a
top_drive: {inertia: 2000.0, viscous_damping: 0.0}
sections:
  - {kind: drill_pipe, length: 2270.0, outer_diameter: 0.127, inner_diameter: 0.1086}
  - {kind: collar, length: 230.0, outer_diameter: 0.14605, inner_diameter: 0.0714375}
bit: {radius: 0.108, inertia: 0.0}
element_length: 10.0
damping: {rate: 0.1}
survey:                       # [measured depth m, inclination deg]; linear in between
  - [0.0, 0.0]
  - [1500.0, 0.0]
  - [2100.0, 60.0]
  - [2500.0, 60.0]
side_friction: {static_coefficient: 0.45, kinetic_coefficient: 0.25, mud_density: 1200.0,
                regularisation_speed: 0.05, stribeck_speed: 1.0}
bit_rock: {weight_on_bit: 0.0}

name: field
description: "well_a: stiff PI in stick-slip until 30 s, then each controller with its model inputs derived from the string, off by estimate_error; over target speed"
base: field_well_a
controllers: [smc3, baseline, stiff_pi, soft_torque, z_torque]
grid:
  preset: [well_a]
  estimate_error: [-0.4, -0.2, 0.0, 0.2, 0.4]
  target_speed: [4.0, 8.0, 12.0]

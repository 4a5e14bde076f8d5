name: uncertainty
description: "Monte Carlo within 1x, 2x, 3x the Table-2 bounds (J_t, k_p, c_p, c_rt around the estimates) and
  +-10 % on the bit friction, over target speed x WOB, every controller, Fig. 9 timeline."
base: fig9_smc3
controllers: [smc1, smc2, smc3, baseline, stiff_pi, soft_torque, z_torque]
grid:
  target_speed: [2.0, 3.0, 4.0, 6.0, 8.0]
  weight_on_bit: [20000.0, 30000.0, 40000.0, 50000.0]
uncertainty:
  samples: 100
  seed: 1
  bounds_scale: 1.0
  relative: {static_friction_coefficient: 0.1, coulomb_friction_coefficient: 0.1}

name: uncertainty
description: "Monte Carlo within 1x, 2x, 3x the Table-2 bounds (J_t, k_p, c_p, c_rt around the estimates) and
  +-10 % on the bit friction, over target speed x WOB, every controller, Fig. 9 timeline."
base: fig9_smc3
controllers:
  smc1: {law: smc1}
  smc2: {law: smc2}
  smc3: {law: smc3}
  baseline: {law: baseline}
  stiff_pi: {law: stiff_pi}
  soft_torque: {law: soft_torque}
  z_torque: {law: z_torque}                                     # drive estimate, at its 1 ms design period
  z_torque_sub: {law: z_torque, params: {pipe_torque: torque_sub}}  # the top-pipe torque measured
grid:
  target_speed: [2.0, 3.0, 4.0, 6.0, 8.0]
  weight_on_bit: [20000.0, 30000.0, 40000.0, 50000.0]
uncertainty:
  samples: 100
  seed: 1
  bounds_scale: 1.0
  relative: {static_friction_coefficient: 0.1, coulomb_friction_coefficient: 0.1}

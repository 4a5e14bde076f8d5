name: strings
description: "The four shipped strings at their nominal values over target speed x WOB, every controller."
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
  preset: [liu, liu_n4, liu_n4_split, navarro_lopez_4dof]
  target_speed: [2.0, 3.0, 4.0, 6.0, 8.0]
  weight_on_bit: [20000.0, 30000.0, 40000.0, 50000.0]

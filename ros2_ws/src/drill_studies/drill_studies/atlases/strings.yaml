name: strings
description: "The four shipped strings at their nominal values over target speed x WOB, every controller."
base: fig9_smc3
controllers: [smc1, smc2, smc3, baseline, stiff_pi, soft_torque, z_torque]
grid:
  preset: [liu, liu_n4, liu_n4_split, navarro_lopez_4dof]
  target_speed: [2.0, 3.0, 4.0, 6.0, 8.0]
  weight_on_bit: [20000.0, 30000.0, 40000.0, 50000.0]

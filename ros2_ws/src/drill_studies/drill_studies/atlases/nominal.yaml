name: nominal
description: "The paper's operating point (Fig. 9 timeline, Liu string, Table-1 values) for every controller."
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

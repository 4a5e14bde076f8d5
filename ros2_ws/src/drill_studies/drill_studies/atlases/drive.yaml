name: drive
description: "Actuator dead time x drive torque rating at the nominal point (3 rad/s, 30 kN), with the
  Table-2 uncertainty (1x), every controller."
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
  actuator_delay: [0.0, 0.05, 0.1, 0.2, 0.5]
  max_torque: [60000.0, 8000.0, 5000.0, 4000.0]
uncertainty:
  samples: 40
  seed: 2
  bounds_scale: 1.0

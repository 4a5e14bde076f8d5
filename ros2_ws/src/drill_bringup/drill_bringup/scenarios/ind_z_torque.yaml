name: ind_z_torque
description: "Beyond the paper: z_torque switched on at 33 s, Omega_d = 3 rad/s (Fig. 9 sequence)"
plant: {preset: liu, step: 0.001}
duration: 200.0
control_period: 0.001
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  z_torque: {law: z_torque, params: {target_speed: 3.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: z_torque}

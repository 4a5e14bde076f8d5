name: ind_soft_torque
description: "Beyond the paper: soft_torque switched on at 33 s, Omega_d = 3 rad/s (Fig. 9 sequence)"
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  soft_torque: {law: soft_torque, params: {target_speed: 3.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: soft_torque}

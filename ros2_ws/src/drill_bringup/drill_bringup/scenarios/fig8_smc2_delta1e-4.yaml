name: fig8_smc2_delta1e-4
description: "Fig. 8: SMC-II with delta = 1e-4"
paper: "With delta = 1e-4 the control torque becomes discontinuous (chattering)."
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc2: {law: smc2, params: {target_speed: 3.0, delta: 0.0001}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc2}

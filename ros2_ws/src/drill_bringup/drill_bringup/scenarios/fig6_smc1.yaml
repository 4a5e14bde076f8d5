name: fig6_smc1
description: "Fig. 6: SMC-I (Eqs. 30+31) switched on at 33 s, Omega_d = 3 rad/s"
paper: "Both speeds stabilised at the desired speed at about t = 140 s; chattering on the table speed and the control torque near the target."
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc1: {law: smc1, params: {target_speed: 3.0, surface_gain: 0.3, eta: 1.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc1}

name: fig11_smc3
description: "Fig. 11: smc3, Omega_d = 4 rad/s, lambda = 0.1, WOB 30 -> 40 kN at 150 s"
paper: "SMC-III tracks 4 rad/s and keeps doing so after the WOB step."
plant: {preset: liu, step: 0.01}
duration: 250.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3, params: {target_speed: 4.0, surface_gain: 0.1}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc3}
  - {time: 150.0, weight_on_bit: 40000.0}

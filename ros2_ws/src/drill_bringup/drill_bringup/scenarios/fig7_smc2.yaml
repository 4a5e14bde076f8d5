name: fig7_smc2
description: "Fig. 7: SMC-II (Eqs. 30+32), delta = 0.1, switched on at 33 s"
paper: "Stick-slip suppressed once switched on at 33 s; chattering removed, the control input smooth near s = 0."
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc2: {law: smc2, params: {target_speed: 3.0, surface_gain: 0.3, eta: 1.0, delta: 0.1, kappa: 1.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc2}

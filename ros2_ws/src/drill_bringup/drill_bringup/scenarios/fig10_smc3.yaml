name: fig10_smc3
description: "Fig. 10(a): SMC-III, Omega_d = 3 rad/s"
paper: "SMC-III suppresses the stick-slip oscillation (as Fig. 9)."
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3, params: {target_speed: 3.0, surface_gain: 0.3}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc3}

name: fig10_baseline
description: "Fig. 10(b): baseline (reconstruction of ref. [5]), Omega_d = 3 rad/s"
paper: "The controller of [5] is unable to suppress the stick-slip oscillations due to parametric uncertainties."
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  baseline: {law: baseline, params: {target_speed: 3.0, surface_gain: 0.3}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: baseline}

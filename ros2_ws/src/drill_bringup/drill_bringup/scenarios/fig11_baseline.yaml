name: fig11_baseline
description: "Fig. 11: baseline, Omega_d = 4 rad/s, lambda = 0.1, WOB 30 -> 40 kN at 150 s"
paper: "The controller of [5] stabilises the system at about 3 rad/s (not 4) and the drill-string exhibits stick-slip again after the WOB step at 150 s."
plant: {preset: liu, step: 0.01}
duration: 250.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  baseline: {law: baseline, params: {target_speed: 4.0, surface_gain: 0.1}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: baseline}
  - {time: 150.0, weight_on_bit: 40000.0}

name: scorecard_wob_steps
description: "Scorecard: Fig. 9 sequence, then WOB steps 30 -> 40 -> 50 -> 20 kN"
plant: {preset: liu, step: 0.01}
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3, params: {target_speed: 3.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc3}
  - {time: 80.0, weight_on_bit: 40000.0}
  - {time: 120.0, weight_on_bit: 50000.0}
  - {time: 160.0, weight_on_bit: 20000.0}

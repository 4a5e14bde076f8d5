name: example_smc3_switch
description: "Short example (committed bag in bags/examples): constant 3,300 N m, SMC-III from 15 s, WOB 35 kN at 22 s"
plant: {preset: liu, step: 0.01}
duration: 30.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 15.0, activate: smc3}
  - {time: 22.0, weight_on_bit: 35000.0}

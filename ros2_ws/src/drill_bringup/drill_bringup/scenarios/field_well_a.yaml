name: field_well_a
description: "Well A (2,500 m, survey to 60 deg, wall friction): stiff PI in first-mode stick-slip, then SoftTorque tuned to the string; a WOB step"
plant: {preset: well_a}                  # a field string: 251 bodies at 10 m elements; the stable step is chosen
duration: 90.0
control_period: 0.01
controllers:                             # model inputs derived from the plant's string (drill_controller.model_inputs)
  stiff_pi: {law: stiff_pi, params: {target_speed: 8.0}, model_inputs: {}}
  soft_torque: {law: soft_torque, params: {target_speed: 8.0}, model_inputs: {}}
timeline:
  - {time: 0.0, activate: stiff_pi}
  - {time: 30.0, activate: soft_torque}
  - {time: 60.0, weight_on_bit: 120000.0}

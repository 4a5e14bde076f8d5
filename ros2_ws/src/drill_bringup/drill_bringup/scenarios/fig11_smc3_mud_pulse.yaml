name: fig11_smc3_mud_pulse
description: "Fig. 11 on mud-pulse telemetry: smc3 on the observer's estimates, Omega_d = 4 rad/s, lambda = 0.1, WOB 30 -> 40 kN at 150 s"
plant: {preset: liu, step: 0.01, node: {lockstep_timeout: 5.0}}  # a frame arriving re-filters up to 36 s of history (about 0.2 s of wall time)
duration: 250.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3, params: {target_speed: 4.0, surface_gain: 0.1}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc3}
  - {time: 150.0, weight_on_bit: 40000.0}
sensing: {mode: mud_pulse}    # surface sensors + 3 bit/s mud pulse at their defaults (docs/sensing.md)

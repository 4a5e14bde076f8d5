name: fig9_smc3_mud_pulse
description: "Fig. 9 on mud-pulse telemetry: SMC-III on the observer's estimates (Eqs. 30+33), delta1 = 1e-2, delta2 = 1e-5, kappa = 1"
plant: {preset: liu, step: 0.01, node: {lockstep_timeout: 5.0}}  # a frame arriving re-filters up to 36 s of history (about 0.2 s of wall time)
duration: 200.0
control_period: 0.01
controllers:
  constant: {law: constant, params: {torque: 3300.0}}
  smc3: {law: smc3, params: {target_speed: 3.0, surface_gain: 0.3, delta1: 0.01, delta2: 0.00001, kappa: 1.0}}
timeline:
  - {time: 0.0, activate: constant}
  - {time: 33.0, activate: smc3}
sensing: {mode: mud_pulse}    # surface sensors + 3 bit/s mud pulse at their defaults (docs/sensing.md)

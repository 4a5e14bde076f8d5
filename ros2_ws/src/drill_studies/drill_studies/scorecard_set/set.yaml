# The scorecard's benchmark set. Changing anything here that changes a score changes `version`.
version: 2
description: "Paper Figs. 9 and 11, a WOB step series, actuator dead time, torque saturation, and the
  1x and 2x Monte Carlo at the paper's operating points; Fig. 9's timeline (constant 3,300 N m, the
  controller under test switched on at 33 s) throughout."
# the references, at their default gains (docs/controllers.md); Z-Torque at its 1 ms design period
references:
  smc3: {law: smc3}
  soft_torque: {law: soft_torque}
  z_torque: {law: z_torque}
  stiff_pi: {law: stiff_pi}
items:
  fig9:
    what: "Fig. 9 (and 10: the same timeline and operating point): 3 rad/s, WOB 30 kN"
    base: fig9_smc3
    grid: {target_speed: [3.0]}
  fig11:
    what: "Fig. 11: 4 rad/s, WOB 30 -> 40 kN at 150 s, 250 s"
    base: fig11_smc3
    grid: {target_speed: [4.0]}
  wob_steps:
    what: "WOB 30 -> 40 -> 50 -> 20 kN at 80, 120, 160 s, 3 rad/s"
    base: wob_steps.yaml
    grid: {target_speed: [3.0]}
  delay:
    what: "Fig. 9 with a 0.1 s drive dead time"
    base: fig9_smc3
    grid: {target_speed: [3.0], actuator_delay: [0.1]}
  saturation:
    what: "Fig. 9 with the drive limited to 5,000 N m"
    base: fig9_smc3
    grid: {target_speed: [3.0], max_torque: [5000.0]}
  fig9_surface:
    what: "Fig. 9 on what the surface gives: the top-drive sensors and the observer (docs/sensing.md)"
    base: fig9_smc3
    grid: {target_speed: [3.0], sensing: [surface]}
  fig9_mud_pulse:
    what: "Fig. 9 on the surface sensors, the observer and mud-pulse telemetry at 3 bit/s"
    base: fig9_smc3
    grid: {target_speed: [3.0], sensing: [mud_pulse]}
  mc_1x:
    what: "Monte Carlo, J_t, k_p, c_p, c_rt within 1x the Table-2 bounds, bit friction +-10 %, 3 and 4 rad/s x 30 and 40 kN"
    base: fig9_smc3
    grid: {target_speed: [3.0, 4.0], weight_on_bit: [30000.0, 40000.0]}
    uncertainty: {samples: 10, seed: 1, bounds_scale: 1.0,
                  relative: {static_friction_coefficient: 0.1, coulomb_friction_coefficient: 0.1}}
  mc_2x:
    what: "Monte Carlo as mc_1x, within 2x the bounds"
    base: fig9_smc3
    grid: {target_speed: [3.0, 4.0], weight_on_bit: [30000.0, 40000.0]}
    uncertainty: {samples: 10, seed: 1, bounds_scale: 2.0,
                  relative: {static_friction_coefficient: 0.1, coulomb_friction_coefficient: 0.1}}
# an external node runs through the graph, one lockstep run at a time: its Monte Carlo takes this
# many samples per cell (the references then the same ones), to finish in about 10 minutes
external_samples: 2

# The paper's gains and estimates (Liu, Table 2 and Section 4); the laws' defaults.
# Units: rad/s, 1/s, N m, kg m^2, N m/rad, N m s/rad.
constant: {torque: 3300.0}          # pre-switch torque (not in the paper; inside the stick-slip band)
smc1:
  target_speed: 3.0                 # Omega_d
  surface_gain: 0.3                 # lambda
  eta: 1.0
  estimates: &table2
    table_inertia: 800.0            # J_t-hat
    pipe_stiffness: 630.0           # k_p-hat
    pipe_damping: 120.0             # c_p-hat
    table_viscous_damping: 350.0    # c_rt-hat
    bound_table_inertia: 150.0      # M_jt
    bound_pipe_stiffness: 100.0     # M_kp
    bound_pipe_damping: 40.0        # M_cp
    bound_table_viscous_damping: 70.0  # M_crt
smc2: {target_speed: 3.0, surface_gain: 0.3, eta: 1.0, delta: 0.1, kappa: 1.0, estimates: *table2}
smc3: {target_speed: 3.0, surface_gain: 0.3, delta1: 0.01, delta2: 0.00001, kappa: 1.0,
       table_term: speed, estimates: *table2}
baseline: {target_speed: 3.0, surface_gain: 0.3, switching_gain: 300.0, delta: 0.1, estimates: *table2}

description: "Liu Table 1 pipe split into 4 segments (J_1/4, 4 k_p, 4 c_p)"
n_pipes: 4
pipe_values: split
table_inertia: 910.0          # J_t [kg m^2]
pipe_inertia: 2800.0          # J_1 [kg m^2]
collar_inertia: 750.0         # J_r [kg m^2]
bit_inertia: 450.0            # J_b [kg m^2]
table_viscous_damping: 410.0  # c_rt [N m s/rad]
pipe_damping: 150.0           # c_p
pipe_collar_damping: 190.0    # c_r
collar_bit_damping: 180.0     # c_b
bit_viscous_damping: 80.0     # c_rb
pipe_stiffness: 700.0         # k_p [N m/rad]
pipe_collar_stiffness: 1080.0 # k_r
collar_bit_stiffness: 910.0   # k_b
static_friction_coefficient: 0.8    # mu_sb
coulomb_friction_coefficient: 0.45  # mu_cb
friction_decay_rate: 0.85           # gamma_b
friction_velocity: 1.0              # v_f [rad/s]
bit_radius: 0.15                    # R_b [m]
weight_on_bit: 30000.0              # W_ob [N]

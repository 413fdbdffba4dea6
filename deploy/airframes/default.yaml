# Default airframe (DESIGN.md section 6): a commonly simulated 0.7 kg X quadrotor.
# Read by sprr::dynamics::LoadQuadrotorParams. Keys carry their units; every key is
# optional (absent keys keep these defaults); unknown keys and out-of-range values fail at load.
# Rotor layout: X, rotor i at 45 + 90 i deg about body z (FLU), drag-torque signs + - + -.
mass_kg: 0.68                           # [0.05, 50] total mass
inertia_xx_kgm2: 0.007                  # [1e-5, 10] moment of inertia about body x (forward)
inertia_yy_kgm2: 0.007                  # [1e-5, 10] moment of inertia about body y (left)
inertia_zz_kgm2: 0.012                  # [1e-5, 10] moment of inertia about body z (up)
arm_length_m: 0.17                      # [0.02, 2] centre of mass to rotor axis
thrust_coeff_N_per_radps2: 8.54858e-6   # [1e-9, 1e-2] k_f, rotor thrust = k_f w^2
moment_ratio_m: 0.016                   # [0, 0.5] c_tau, rotor yaw torque = c_tau * thrust
rotor_speed_max_radps: 838.0            # [1, 1e4] maximum rotor speed
rotor_speed_min_radps: 0.0              # [0, 1e4] minimum (idle) rotor speed
motor_time_constant_s: 0.0125           # [1e-3, 1] first-order motor lag
linear_drag_Ns_per_m: 0.0               # [0, 10] F_drag = -c_d v_world; 0 disables
gravity_mps2: 9.81                      # [0, 20]

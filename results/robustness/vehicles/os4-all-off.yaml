# OS4 quadrotor of Bouabdallah & Siegwart (2005), the model source of Baldini et al. (2017).
# One key per line, SI units in the key names. Frames: body x forward, y left, z up.
mass_kg: 0.65                 # total mass
arm_length_m: 0.23            # centre to rotor axis
Ix_kg_m2: 7.5e-3              # about body x, through the CoG
Iy_kg_m2: 7.5e-3              # about body y
Iz_kg_m2: 1.3e-2              # about body z
rotor_inertia_kg_m2: 6.0e-5   # J_R
thrust_coeff_n_s2: 3.13e-5    # c: f = c Omega^2; hover at sqrt(m g / 4 c) = 225.7 rad/s
drag_coeff_n_m_s2: 7.5e-7     # d: q = d Omega |Omega| (some copies carry the typo 7.5e-5)
# No maximum is published for OS4. 320 rad/s gives 4 c Omega_max^2 = 12.8 N against a
# weight of 6.38 N: thrust-to-weight 2.0, a usual margin for an agile quadrotor.
max_rotor_speed_rad_s: 320.0
motor_time_constant_s: 0.0    # first-order rotor lag; 0 = ideal rotors, as in the paper
gravity_m_s2: 9.81
crash_speed_m_s: 2.0          # touching the ground faster than this is a crash
# Products of inertia (eq 5) and CoG offset default to 0: the paper's symmetric quadrotor.
# disturbances:               # all off by default; see README "Disturbances"
#   wind_ned_m_s: [0.0, 2.0, 0.0]
#   gust_std_m_s: 0.5
#   drag_linear_n_s_m: 0.1
#   noise_position_std_m: 0.01
#   true_mass_scale: 1.2
#   seed: 0

# robustness scenario 'all-off' (gcs/reproduce.py)
disturbances:
  drag_linear_n_s_m: 0.2
  gust_std_m_s: 0.5
  gust_time_constant_s: 1.0
  noise_attitude_std_rad: 0.005
  noise_position_std_m: 0.01
  noise_rate_std_rad_s: 0.01
  noise_velocity_std_m_s: 0.02
  seed: 0
  true_inertia_scale: 1.2
  true_mass_scale: 1.2
  wind_ned_m_s:
  - 0.0
  - 2.0
  - 0.0

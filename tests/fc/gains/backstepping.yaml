# Backstepping (paper §3.2, eq 42). Hand-tuned gains: the closed-loop tests measure against these (the shipped defaults are PSO results).
# Each pair closes s^2 + (a_i + a_j) s + a_i a_j + 1: 8, 8 gives w_n = 8.1 rad/s, zeta = 0.99.
alpha1: 8.0    # 1/s, roll
alpha2: 8.0    # 1/s, roll rate
alpha3: 8.0    # 1/s, pitch
alpha4: 8.0    # 1/s, pitch rate
alpha5: 5.0    # 1/s, yaw
alpha6: 5.0    # 1/s, yaw rate
alpha7: 4.0    # 1/s, altitude
alpha8: 4.0    # 1/s, vertical speed

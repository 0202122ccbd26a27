# PSO search bounds for backstepping (paper eq 42): key: [lower, upper].
# Each pair closes s^2 + (a_i + a_j) s + a_i a_j + 1; 0.5-25 spans closed-loop
# frequencies from about 1 rad/s (slower than the outer loop) to 25 rad/s (a tenth of
# the 250 Hz control rate).
alpha1: [0.5, 25.0]   # 1/s, roll
alpha2: [0.5, 25.0]   # 1/s, roll rate
alpha3: [0.5, 25.0]   # 1/s, pitch
alpha4: [0.5, 25.0]   # 1/s, pitch rate
alpha5: [0.5, 15.0]   # 1/s, yaw
alpha6: [0.5, 15.0]   # 1/s, yaw rate
alpha7: [0.5, 15.0]   # 1/s, altitude
alpha8: [0.5, 15.0]   # 1/s, vertical speed

# PSO search bounds for backstepping (paper eq 42): key: [lower, upper].
# Each pair (alpha_i, alpha_j) closes s^2 + (a_i + a_j) s + a_i a_j + 1 on its channel.
alpha1: [0.5, 25.0]   # 1/s, roll: from about 1 rad/s (slower than the outer loop) to 25 rad/s, a tenth of 250 Hz
alpha2: [0.5, 25.0]   # 1/s, roll rate: as alpha1
alpha3: [0.5, 25.0]   # 1/s, pitch: as roll (symmetric airframe)
alpha4: [0.5, 25.0]   # 1/s, pitch rate: as alpha3
alpha5: [0.5, 15.0]   # 1/s, yaw: the yaw reference is constant, 15 rad/s is ample
alpha6: [0.5, 15.0]   # 1/s, yaw rate: as alpha5
alpha7: [0.5, 15.0]   # 1/s, altitude: 15 rad/s is past what 2:1 thrust-to-weight can follow on a 1 m step
alpha8: [0.5, 15.0]   # 1/s, vertical speed: as alpha7

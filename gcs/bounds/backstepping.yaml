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
# The shared outer loop and the attitude-command filter, tuned only when asked for by name
# (`gcs tune --params ... POS_KP POS_KD POS_FILT_W`); the paper keeps kp = 2, kd = 1 fixed.
POS_KP: [0.5, 25.0]      # 1/s^2: s^2 + kd s + kp, w_n = sqrt(kp) from 0.7 to 5 rad/s, below the attitude loops
POS_KD: [0.5, 10.0]      # 1/s: damping ratio kd / (2 w_n) up to 1 at the top kp
POS_FILT_W: [10.0, 200.0]  # rad/s: lag 2/w from 200 ms to 10 ms; 200 rad/s is a quarter of 250 Hz's Nyquist

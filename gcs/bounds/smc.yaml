# PSO search bounds for sliding mode (paper Table 1): key: [lower, upper].
# Inside its boundary layer each SMC pair acts like a PD with kd = b sigma / eps and
# kp = K kd, so the bounds span from sluggish to the edge of what 250 Hz control and
# a 2:1 thrust-to-weight allow.
K1: [1.0, 20.0]      # 1/s, roll surface slope: pole of the sliding surface, 0.05-1 s
K2: [1.0, 20.0]      # 1/s, pitch, as roll (symmetric airframe)
K3: [0.5, 10.0]      # 1/s, yaw: the yaw reference is constant, slower is enough
K4: [0.5, 10.0]      # 1/s, altitude; the hover offset eps4/K4 shrinks as K4 grows
eps1: [0.1, 5.0]     # rad/s, roll boundary layer; below 0.1 chattering at 250 Hz
eps2: [0.1, 5.0]     # rad/s, pitch
eps3: [0.1, 5.0]     # rad/s, yaw
eps4: [0.05, 3.0]    # m/s, altitude
sigma1: [0.05, 3.0]  # N on U2; 3 N is about the full roll authority near hover
sigma2: [0.05, 3.0]  # N on U3
sigma3: [0.01, 0.3]  # N*m on U4; the yaw torque range near hover is about 0.15 N*m
sigma4: [0.1, 10.0]  # N on U1; thrust spans 0-12.8 N, weight 6.4 N
# The shared outer loop and the attitude-command filter, tuned only when asked for by name
# (`gcs tune --params ... POS_KP POS_KD POS_FILT_W`); the paper keeps kp = 2, kd = 1 fixed.
POS_KP: [0.5, 25.0]      # 1/s^2: s^2 + kd s + kp, w_n = sqrt(kp) from 0.7 to 5 rad/s, below the attitude loops
POS_KD: [0.5, 10.0]      # 1/s: damping ratio kd / (2 w_n) up to 1 at the top kp
POS_FILT_W: [10.0, 200.0]  # rad/s: lag 2/w from 200 ms to 10 ms; 200 rad/s is a quarter of 250 Hz's Nyquist

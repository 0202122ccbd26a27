# PSO search bounds for PID (paper section 3.3): key: [lower, upper].
# Roll/pitch: phi'' = b1 U2 with b1 = l/Ix = 30.7 1/(kg*m), yaw: psi'' = U4/Iz = 76.9 U4,
# altitude: z'' = U1/m - g around the hover feed-forward (m = 0.65 kg).
P_phi: [0.2, 8.0]       # N/rad: w_n = sqrt(30.7 P) from 2.5 rad/s (sluggish) to 16 rad/s (a 16th of 250 Hz)
I_phi: [0.0, 3.0]       # N/(rad*s): 0 = none; 3 with the top P puts the integral zero I/P at 0.4 rad/s
D_phi: [0.02, 1.5]      # N*s/rad: damping ratio 30.7 D / (2 w_n) from 0.12 (bottom P) to 1.5 (top P)
P_theta: [0.2, 8.0]     # N/rad: as roll (symmetric airframe, Iy = Ix)
I_theta: [0.0, 3.0]     # N/(rad*s): as roll
D_theta: [0.02, 1.5]    # N*s/rad: as roll
P_psi: [0.02, 2.0]      # N*m/rad: w_n = sqrt(76.9 P) from 1.2 to 12 rad/s; the yaw reference is constant
I_psi: [0.0, 0.5]       # N*m/(rad*s): 0 = none; small, the yaw torque range near hover is about 0.15 N*m
D_psi: [0.005, 0.5]     # N*m*s/rad: damping ratio 76.9 D / (2 w_n) from 0.15 to 1.5
P_z: [0.5, 20.0]        # N/m: w_n = sqrt(P/m) from 0.9 to 5.5 rad/s; 20 N/m asks full thrust margin (6.4 N) at 0.3 m
I_z: [0.0, 10.0]        # N/(m*s): 0 = none (the feed-forward holds the weight); up to a zero at 0.5 rad/s
D_z: [0.2, 10.0]        # N*s/m: damping ratio D / (2 m w_n) from 0.17 (bottom P) to 1.4 (top P)
# The shared outer loop and the attitude-command filter, tuned only when asked for by name
# (`gcs tune --params ... POS_KP POS_KD POS_FILT_W`); the paper keeps kp = 2, kd = 1 fixed.
POS_KP: [0.5, 25.0]      # 1/s^2: s^2 + kd s + kp, w_n = sqrt(kp) from 0.7 to 5 rad/s, below the attitude loops
POS_KD: [0.5, 10.0]      # 1/s: damping ratio kd / (2 w_n) up to 1 at the top kp
POS_FILT_W: [10.0, 200.0]  # rad/s: lag 2/w from 200 ms to 10 ms; 200 rad/s is a quarter of 250 Hz's Nyquist

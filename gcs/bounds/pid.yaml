# PSO search bounds for PID (paper section 3.3): key: [lower, upper].
# Roll/pitch: phi'' = 30.7 U2, so P in [0.2, 8] N/rad spans w_n from 2.5 to 16 rad/s;
# D up to 1.5 N*s/rad gives up to twice critical damping at the top. Yaw: psi'' = 76.9 U4.
# Altitude: z'' = U1/m - g around the hover feed-forward (m = 0.65 kg).
P_phi: [0.2, 8.0]       # N/rad
I_phi: [0.0, 3.0]       # N/(rad*s)
D_phi: [0.02, 1.5]      # N*s/rad
P_theta: [0.2, 8.0]     # N/rad
I_theta: [0.0, 3.0]     # N/(rad*s)
D_theta: [0.02, 1.5]    # N*s/rad
P_psi: [0.02, 2.0]      # N*m/rad
I_psi: [0.0, 0.5]       # N*m/(rad*s)
D_psi: [0.005, 0.5]     # N*m*s/rad
P_z: [0.5, 20.0]        # N/m
I_z: [0.0, 10.0]        # N/(m*s)
D_z: [0.2, 10.0]        # N*s/m

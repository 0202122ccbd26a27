# PID (paper §3.3). Hand-tuned gains: the closed-loop tests measure against these (the shipped defaults are PSO results).
# Roll/pitch: phi'' = b1 U2 with b1 = 30.7, so P = 2.1, D = 0.42 give w_n = 8, zeta = 0.8.
P_phi: 2.1       # N/rad
I_phi: 0.5       # N/(rad*s)
D_phi: 0.42      # N*s/rad
P_theta: 2.1     # N/rad
I_theta: 0.5     # N/(rad*s)
D_theta: 0.42    # N*s/rad
P_psi: 0.33      # N*m/rad; psi'' = U4 / Iz = 76.9 U4
I_psi: 0.05      # N*m/(rad*s)
D_psi: 0.1       # N*m*s/rad
P_z: 5.9         # N/m; z'' = U1/m - g around the hover feed-forward
I_z: 2.0         # N/(m*s)
D_z: 3.1         # N*s/m
N: 50.0          # rad/s, derivative filter

# PID with physical limits instead of narrow gain ranges (issue 16's protocol c): every
# gain over decades, searched in log10 (an I or D of 0.001 is as good as none); the
# campaign's limits say what is physically acceptable
# (`--limit tilt=0.5 --limit tilt_rate=3 --limit saturation=0`).
P_phi: [0.01, 100.0, log]     # N/rad
I_phi: [0.001, 100.0, log]    # N/(rad*s)
D_phi: [0.001, 100.0, log]    # N*s/rad
P_theta: [0.01, 100.0, log]   # N/rad
I_theta: [0.001, 100.0, log]  # N/(rad*s)
D_theta: [0.001, 100.0, log]  # N*s/rad
P_psi: [0.01, 100.0, log]     # N*m/rad
I_psi: [0.001, 100.0, log]    # N*m/(rad*s)
D_psi: [0.001, 100.0, log]    # N*m*s/rad
P_z: [0.01, 100.0, log]       # N/m
I_z: [0.001, 100.0, log]      # N/(m*s)
D_z: [0.001, 100.0, log]      # N*s/m
POS_KP: [0.1, 50.0, log]    # 1/s^2
POS_KD: [0.1, 50.0, log]    # 1/s
POS_FILT_W: [5.0, 1000.0, log]  # rad/s

# Sliding mode with physical limits instead of narrow gain ranges (issue 16's protocol c):
# every gain over decades, searched in log10, and what is physically acceptable said by
# the campaign's limits (`--limit tilt=0.5 --limit tilt_rate=3 --limit saturation=0`).
K1: [0.1, 100.0, log]     # 1/s
K2: [0.1, 100.0, log]     # 1/s
K3: [0.1, 100.0, log]     # 1/s
K4: [0.1, 100.0, log]     # 1/s
eps1: [0.01, 50.0, log]   # rad/s
eps2: [0.01, 50.0, log]   # rad/s
eps3: [0.01, 50.0, log]   # rad/s
eps4: [0.01, 50.0, log]   # m/s
sigma1: [0.01, 50.0, log]  # N
sigma2: [0.01, 50.0, log]  # N
sigma3: [0.01, 50.0, log]  # N*m
sigma4: [0.01, 50.0, log]  # N
POS_KP: [0.1, 50.0, log]    # 1/s^2
POS_KD: [0.1, 50.0, log]    # 1/s
POS_FILT_W: [5.0, 1000.0, log]  # rad/s

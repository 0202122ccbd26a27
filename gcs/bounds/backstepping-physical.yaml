# Backstepping with physical limits instead of narrow gain ranges (issue 16's protocol c):
# every gain over three decades, searched in log10; the campaign's limits say what is
# physically acceptable (`--limit tilt=0.5 --limit tilt_rate=3 --limit saturation=0`).
alpha1: [0.1, 100.0, log]   # 1/s
alpha2: [0.1, 100.0, log]   # 1/s
alpha3: [0.1, 100.0, log]   # 1/s
alpha4: [0.1, 100.0, log]   # 1/s
alpha5: [0.1, 100.0, log]   # 1/s
alpha6: [0.1, 100.0, log]   # 1/s
alpha7: [0.1, 100.0, log]   # 1/s
alpha8: [0.1, 100.0, log]   # 1/s
POS_KP: [0.1, 50.0, log]    # 1/s^2
POS_KD: [0.1, 50.0, log]    # 1/s
POS_FILT_W: [5.0, 1000.0, log]  # rad/s

# Sliding mode (paper §3.1, Table 1). Hand-tuned gains: the closed-loop tests measure against these (the shipped defaults are PSO results).
# Linearised inside the boundary layers: roll/pitch behave like a PD with
# kd = b1 sigma/eps = 30.7*0.6/1.5 = 12.3 1/s and kp = K kd = 74 1/s^2.
K1: 6.0        # 1/s, roll surface slope
K2: 6.0        # 1/s, pitch surface slope
K3: 3.0        # 1/s, yaw surface slope
K4: 4.0        # 1/s, altitude surface slope
eps1: 1.5      # rad/s, roll boundary layer
eps2: 1.5      # rad/s, pitch boundary layer
eps3: 1.0      # rad/s, yaw boundary layer
eps4: 0.5      # m/s, altitude boundary layer
sigma1: 0.6    # N, roll margin on U2
sigma2: 0.6    # N, pitch margin on U3
sigma3: 0.1    # N*m, yaw margin on U4
sigma4: 4.0    # N, altitude margin on U1

# smc: PSO-tuned by `python -m gcs reproduce`, the paper's protocol (a): the best of seeds 0, 1, 2, 3, 4 (seed 3, fitness 0.836542 on the figure-8);
# results/campaigns/smc-seed3/. Bounds and their reasons: gcs/bounds/.
K1: 13.170591354370117   # 1/s, roll surface slope
K2: 19.672006607055664   # 1/s, pitch surface slope
K3: 2.3893673419952393   # 1/s, yaw surface slope
K4: 10.0   # 1/s, altitude surface slope
eps1: 0.10000000149011612   # rad/s, roll boundary layer
eps2: 5.0   # rad/s, pitch boundary layer
eps3: 1.9072320461273193   # rad/s, yaw boundary layer
eps4: 0.05000000074505806   # m/s, altitude boundary layer
sigma1: 0.788959801197052   # N, roll switching margin (on U2)
sigma2: 2.6695895195007324   # N, pitch switching margin (on U3)
sigma3: 0.009999999776482582   # N·m, yaw switching margin (on U4)
sigma4: 9.77245044708252   # N, altitude switching margin (on U1)
outer_loop:   # shared outer loop (eq 41-42), not tuned by the paper's PSO
  kp: 2.0   # 1/s²
  kd: 1.0   # 1/s

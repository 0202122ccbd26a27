# smc: PSO-tuned by `python -m gcs reproduce`: the best of seeds 0, 1, 2, 3, 4 (seed 3, total IAE 0.836542 on the figure-8);
# results/campaigns/smc-seed3/. Bounds and their reasons: gcs/bounds/smc.yaml.
K1: 13.170591354370117   # 1/s, sliding mode K1
K2: 19.672006607055664   # 1/s, sliding mode K2
K3: 2.3893673419952393   # 1/s, sliding mode K3
K4: 10.0   # 1/s, sliding mode K4
eps1: 0.10000000149011612   # rad/s (m/s for 4), sliding mode eps1
eps2: 5.0   # rad/s (m/s for 4), sliding mode eps2
eps3: 1.9072320461273193   # rad/s (m/s for 4), sliding mode eps3
eps4: 0.05000000074505806   # rad/s (m/s for 4), sliding mode eps4
sigma1: 0.788959801197052   # N (N·m for 3), sliding mode sigma1
sigma2: 2.6695895195007324   # N (N·m for 3), sliding mode sigma2
sigma3: 0.009999999776482582   # N (N·m for 3), sliding mode sigma3
sigma4: 9.77245044708252   # N (N·m for 3), sliding mode sigma4
outer_loop:   # shared outer loop (eq 41-42), not tuned by the paper's PSO
  kp: 2.0   # 1/s²
  kd: 1.0   # 1/s

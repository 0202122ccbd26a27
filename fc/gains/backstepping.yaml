# backstepping: PSO-tuned by `python -m gcs reproduce`: the best of seeds 0, 1, 2, 3, 4 (seed 0, total IAE 0.826162 on the figure-8);
# results/campaigns/backstepping-seed0/. Bounds and their reasons: gcs/bounds/backstepping.yaml.
alpha1: 25.0   # 1/s, backstepping alpha1
alpha2: 25.0   # 1/s, backstepping alpha2
alpha3: 25.0   # 1/s, backstepping alpha3
alpha4: 25.0   # 1/s, backstepping alpha4
alpha5: 0.5   # 1/s, backstepping alpha5
alpha6: 0.5   # 1/s, backstepping alpha6
alpha7: 15.0   # 1/s, backstepping alpha7
alpha8: 15.0   # 1/s, backstepping alpha8
outer_loop:   # shared outer loop (eq 41-42), not tuned by the paper's PSO
  kp: 2.0   # 1/s²
  kd: 1.0   # 1/s

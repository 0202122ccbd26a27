# backstepping: PSO-tuned by `python -m gcs reproduce`, the paper's protocol (a): the best of seeds 0, 1, 2, 3, 4 (seed 0, fitness 0.826162 on the figure-8);
# results/campaigns/backstepping-seed0/. Bounds and their reasons: gcs/bounds/.
alpha1: 25.0   # 1/s, backstepping alpha1: roll
alpha2: 25.0   # 1/s, backstepping alpha2: roll rate
alpha3: 25.0   # 1/s, backstepping alpha3: pitch
alpha4: 25.0   # 1/s, backstepping alpha4: pitch rate
alpha5: 0.5   # 1/s, backstepping alpha5: yaw
alpha6: 0.5   # 1/s, backstepping alpha6: yaw rate
alpha7: 15.0   # 1/s, backstepping alpha7: altitude
alpha8: 15.0   # 1/s, backstepping alpha8: altitude rate
outer_loop:   # shared outer loop (eq 41-42), not tuned by the paper's PSO
  kp: 2.0   # 1/s²
  kd: 1.0   # 1/s

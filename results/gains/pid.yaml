# pid: PSO-tuned by `python -m gcs reproduce`, the paper's protocol (a): the best of seeds 0, 1, 2, 3, 4 (seed 1, fitness 0.696318 on the figure-8);
# results/campaigns/pid-seed1/. Bounds and their reasons: gcs/bounds/.
P_phi: 1.2944608926773071   # N/rad, PID P gain on phi
I_phi: 2.891080617904663   # N/(rad·s), PID I gain on phi
D_phi: 0.15652352571487427   # N·s/rad, PID D gain on phi
P_theta: 1.144378662109375   # N/rad, PID P gain on theta
I_theta: 2.222341775894165   # N/(rad·s), PID I gain on theta
D_theta: 0.18456870317459106   # N·s/rad, PID D gain on theta
P_psi: 1.2916487455368042   # N·m/rad, PID P gain on psi
I_psi: 0.04126523435115814   # N·m/(rad·s), PID I gain on psi
D_psi: 0.5   # N·m·s/rad, PID D gain on psi
P_z: 20.0   # N/m, PID P gain on z
I_z: 0.0   # N/(m·s), PID I gain on z
D_z: 10.0   # N·s/m, PID D gain on z
N: 50.0   # rad/s, PID derivative filter coefficient N
outer_loop:   # shared outer loop (eq 41-42), not tuned by the paper's PSO
  kp: 2.0   # 1/s²
  kd: 1.0   # 1/s

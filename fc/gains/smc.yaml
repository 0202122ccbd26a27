# smc: PSO-tuned by `python -m gcs reproduce`, protocol c: (b) with physical limits and robust fitness: the best of seeds 0, 1, 2, 3, 4 whose gains complete every robustness scenario (seed 1, fitness 101.001131 on the figure-8);
# results/campaigns-c/smc-seed1/. Bounds and their reasons: gcs/bounds/.
K1: 22.776409149169922   # 1/s, roll surface slope
K2: 11.772180557250977   # 1/s, pitch surface slope
K3: 0.35760968923568726   # 1/s, yaw surface slope
K4: 31.351091384887695   # 1/s, altitude surface slope
eps1: 2.5509040355682373   # rad/s, roll boundary layer
eps2: 0.06385740637779236   # rad/s, pitch boundary layer
eps3: 25.805660247802734   # rad/s, yaw boundary layer
eps4: 0.018564606085419655   # m/s, altitude boundary layer
sigma1: 5.176178455352783   # N, roll switching margin (on U2)
sigma2: 0.04644041508436203   # N, pitch switching margin (on U3)
sigma3: 0.033140409737825394   # N·m, yaw switching margin (on U4)
sigma4: 1.277806043624878   # N, altitude switching margin (on U1)
outer_loop:   # shared outer loop (eq 41-42), tuned with the law
  kp: 49.43129348754883   # 1/s², outer loop position gain (eq 42 reading: 2)
  kd: 17.292930603027344   # 1/s, outer loop velocity gain (eq 42 reading: 1)
  omega_f: 19.15976333618164   # rad/s, natural frequency of the φd/θd command filter (lag 2/ω)
  tilt_max: 0.5   # rad, clamp on the commanded |φd| and |θd|
  ref_mode: 0.0   # enum, φ̇d, φ̈d, θ̇d, θ̈d: 0 command filter, 1 analytic (eq 41 differentiated)

# pid: PSO-tuned by `python -m gcs reproduce`, protocol c: (b) with physical limits and robust fitness: the best of seeds 0, 1, 2, 3, 4 whose gains complete every robustness scenario (seed 3, fitness 0.739246 on the figure-8);
# passed over: seed 0 (fitness 0.615590, did not complete: inertia);
# passed over: seed 2 (fitness 0.709842, did not complete: mass);
# results/campaigns-c/pid-seed3/. Bounds and their reasons: gcs/bounds/.
P_phi: 6.144418716430664   # N/rad, PID P gain on phi
I_phi: 0.03487866371870041   # N/(rad·s), PID I gain on phi
D_phi: 0.36967551708221436   # N·s/rad, PID D gain on phi
P_theta: 6.929635524749756   # N/rad, PID P gain on theta
I_theta: 0.6395946145057678   # N/(rad·s), PID I gain on theta
D_theta: 0.25022560358047485   # N·s/rad, PID D gain on theta
P_psi: 0.5315776467323303   # N·m/rad, PID P gain on psi
I_psi: 0.2616632878780365   # N·m/(rad·s), PID I gain on psi
D_psi: 0.009829098358750343   # N·m·s/rad, PID D gain on psi
P_z: 64.27017211914062   # N/m, PID P gain on z
I_z: 0.041113317012786865   # N/(m·s), PID I gain on z
D_z: 0.3001818060874939   # N·s/m, PID D gain on z
N: 50.0   # rad/s, PID derivative filter coefficient N
outer_loop:   # shared outer loop (eq 41-42), tuned with the law
  kp: 37.193973541259766   # 1/s², outer loop position gain (eq 42 reading: 2)
  kd: 2.387098789215088   # 1/s, outer loop velocity gain (eq 42 reading: 1)
  omega_f: 378.12396240234375   # rad/s, natural frequency of the φd/θd command filter (lag 2/ω)
  tilt_max: 0.5   # rad, clamp on the commanded |φd| and |θd|
  ref_mode: 0.0   # enum, φ̇d, φ̈d, θ̇d, θ̈d: 0 command filter, 1 analytic (eq 41 differentiated)

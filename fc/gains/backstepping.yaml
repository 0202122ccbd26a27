# backstepping: PSO-tuned by `python -m gcs reproduce`, protocol c: (b) with physical limits and robust fitness: the best of seeds 0, 1, 2, 3, 4 whose gains complete every robustness scenario (seed 4, fitness 0.619530 on the figure-8);
# results/campaigns-c/backstepping-seed4/. Bounds and their reasons: gcs/bounds/.
alpha1: 12.546319007873535   # 1/s, backstepping alpha1: roll
alpha2: 11.40922737121582   # 1/s, backstepping alpha2: roll rate
alpha3: 13.432887077331543   # 1/s, backstepping alpha3: pitch
alpha4: 1.471935510635376   # 1/s, backstepping alpha4: pitch rate
alpha5: 1.3057036399841309   # 1/s, backstepping alpha5: yaw
alpha6: 0.10003659129142761   # 1/s, backstepping alpha6: yaw rate
alpha7: 15.0463285446167   # 1/s, backstepping alpha7: altitude
alpha8: 8.338189125061035   # 1/s, backstepping alpha8: altitude rate
outer_loop:   # shared outer loop (eq 41-42), tuned with the law
  kp: 42.685150146484375   # 1/s², outer loop position gain (eq 42 reading: 2)
  kd: 17.7568359375   # 1/s, outer loop velocity gain (eq 42 reading: 1)
  omega_f: 17.124767303466797   # rad/s, natural frequency of the φd/θd command filter (lag 2/ω)
  tilt_max: 0.5   # rad, clamp on the commanded |φd| and |θd|
  ref_mode: 0.0   # enum, φ̇d, φ̈d, θ̇d, θ̈d: 0 command filter, 1 analytic (eq 41 differentiated)

# best of 500 trials, total IAE 0.058144381961813353
controller: backstepping
alpha1: 25.0
alpha2: 25.0
alpha3: 25.0
alpha4: 25.0
alpha5: 14.993992805480957
alpha6: 13.275884628295898
alpha7: 14.728172302246094
alpha8: 15.0
outer_loop:
  kp: 1.312609076499939
  kd: 10.0
  omega_f: 70.6489028930664
  tilt_max: 0.5
  ref_mode: 0.0

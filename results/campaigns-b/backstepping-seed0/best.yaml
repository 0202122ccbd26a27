# best of 500 trials, total IAE 0.034672877257488396
controller: backstepping
alpha1: 25.0
alpha2: 25.0
alpha3: 25.0
alpha4: 25.0
alpha5: 11.938837051391602
alpha6: 14.979564666748047
alpha7: 13.331809043884277
alpha8: 14.978151321411133
outer_loop:
  kp: 25.0
  kd: 10.0
  omega_f: 70.87794494628906
  tilt_max: 0.5
  ref_mode: 0.0

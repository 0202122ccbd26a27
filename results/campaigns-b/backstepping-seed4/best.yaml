# best of 500 trials, total IAE 0.034665941893933037
controller: backstepping
alpha1: 25.0
alpha2: 25.0
alpha3: 25.0
alpha4: 25.0
alpha5: 12.391074180603027
alpha6: 11.330763816833496
alpha7: 15.0
alpha8: 15.0
outer_loop:
  kp: 25.0
  kd: 10.0
  omega_f: 70.68379974365234
  tilt_max: 0.5
  ref_mode: 0.0

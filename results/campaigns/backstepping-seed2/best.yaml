# best of 500 trials, total IAE 0.82616205098210316
controller: backstepping
alpha1: 25.0
alpha2: 25.0
alpha3: 25.0
alpha4: 25.0
alpha5: 0.5
alpha6: 0.5
alpha7: 15.0
alpha8: 15.0
outer_loop:
  kp: 2.0
  kd: 1.0

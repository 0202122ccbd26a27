# best of 500 trials, total IAE 0.078959878413136009
controller: pid
P_phi: 8.0
I_phi: 0.0
D_phi: 1.5
P_theta: 7.888538837432861
I_theta: 3.0
D_theta: 1.5
P_psi: 1.5009201765060425
I_psi: 0.4692480266094208
D_psi: 0.004999999888241291
P_z: 20.0
I_z: 0.0
D_z: 10.0
N: 50.0
outer_loop:
  kp: 25.0
  kd: 10.0
  omega_f: 200.0
  tilt_max: 0.5
  ref_mode: 0.0

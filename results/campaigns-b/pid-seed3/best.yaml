# best of 500 trials, total IAE 0.078792672503036287
controller: pid
P_phi: 8.0
I_phi: 3.0
D_phi: 1.5
P_theta: 8.0
I_theta: 3.0
D_theta: 1.5
P_psi: 0.019999999552965164
I_psi: 0.05360303446650505
D_psi: 0.01615838147699833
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

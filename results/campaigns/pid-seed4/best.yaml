# best of 500 trials, total IAE 0.79065906637686112
controller: pid
P_phi: 8.0
I_phi: 3.0
D_phi: 0.039457689970731735
P_theta: 1.9917389154434204
I_theta: 3.0
D_theta: 0.5634697675704956
P_psi: 0.28801387548446655
I_psi: 0.5
D_psi: 0.5
P_z: 20.0
I_z: 0.0
D_z: 10.0
N: 50.0
outer_loop:
  kp: 2.0
  kd: 1.0

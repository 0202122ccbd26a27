# best of 500 trials, total IAE 0.79612509421123423
controller: pid
P_phi: 8.0
I_phi: 3.0
D_phi: 1.4914922714233398
P_theta: 1.1659563779830933
I_theta: 3.0
D_theta: 0.2539494037628174
P_psi: 1.998429536819458
I_psi: 0.4173612594604492
D_psi: 0.2060515135526657
P_z: 20.0
I_z: 0.0
D_z: 10.0
N: 50.0
outer_loop:
  kp: 2.0
  kd: 1.0

# best of 500 trials, total IAE 0.76575705861769894
controller: pid
P_phi: 1.2834922075271606
I_phi: 3.0
D_phi: 0.15829481184482574
P_theta: 7.9200897216796875
I_theta: 0.0
D_theta: 0.33036938309669495
P_psi: 0.6461315751075745
I_psi: 0.0
D_psi: 0.5
P_z: 20.0
I_z: 0.0
D_z: 9.945806503295898
N: 50.0
outer_loop:
  kp: 2.0
  kd: 1.0

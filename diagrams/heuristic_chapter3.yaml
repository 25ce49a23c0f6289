# Chapter 3's learning parameters (thesis 3.1.2): |F_x| 2 N, |T_y| 0.05 N m.
# On this station they limit-cycle (see HeuristicConfig); kept to show it.
heuristic:
  target_normal_force_N: 10.0
  shear_threshold_N: 2.0
  torque_threshold_Nm: 0.05
  increment_m: 0.002
  max_steps: 300

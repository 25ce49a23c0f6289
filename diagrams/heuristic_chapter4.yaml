# Chapter 4's thresholds (thesis 4.1.2), the defaults: |F_x| 7.5 N, |T_y| 0.15 N m.
heuristic:
  target_normal_force_N: 10.0
  shear_threshold_N: 7.5
  torque_threshold_Nm: 0.15
  increment_m: 0.002

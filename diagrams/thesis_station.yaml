# The thesis's clamping station (sections 3.1.1 and 4.1.1), every value at its default.
# Copy this file, change what differs on your hardware, and pass it with --config.
station:
  tool_location_m: 0.415        # X_w, mount to tool guide (thesis: 315-415 mm)
  time_step_s: 0.005
  arm:
    tool_stiffness_normal_N_per_mm: 5.17
    tool_stiffness_shear_N_per_mm: 6.30
    calibration_location_m: 0.415
    min_joint_move_rad: 0.005   # appendix B
    joint_velocity_limit_rad_per_s: [0.628, 0.628, 0.838]
    command_period_s: 0.01
    joint_sensor: link          # after the joints' compliance (Kinova: output-side sensor)
    command_latency_s: 0.01     # one 100 Hz API cycle (assumption)
    velocity_time_constant_s: [0.04, 0.04, 0.027]  # motor velocity lag (assumption)
  beam:
    youngs_modulus_Pa: 68.9e9   # 6061-T6
    width_m: 0.0189
    thickness_m: 0.00315
    length_m: 0.600
    clamp_length_m: 0.031
    num_links: 10
    mount_axial_stiffness_N_per_m: 10120.0
  sensor:
    accuracy_95_fraction: [0.0100, 0.0125, 0.0150]
    seed: 0
safety:                         # the safety stop every controller shares
  normal_N: 30.0
  shear_N: 30.0
  torque_Nm: 1.0
push:
  distance_m: 0.014
  duration_s: 4.0
  hold_s: 2.0

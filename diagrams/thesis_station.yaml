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
    encoder_counts_per_turn: [3686400, 3686400, 2534400]  # KA-75+, KA-58 (kinova-ros issue 243)
    command_streaming_rate_hz: 100.0  # Kinova requires exactly 100 Hz (kinova-ros README)
    command_buffer_size: 2000         # the arm's command buffer (kinova-ros README)
    velocity_deadband_rad_per_s: 0.0  # none published at joint level (assumption: off)
    joint_coulomb_friction_Nm: [0.0, 0.0, 0.0]  # none published (assumption: off)
  beam:
    youngs_modulus_Pa: 68.9e9   # 6061-T6
    width_m: 0.0189
    thickness_m: 0.00315
    length_m: 0.600
    clamp_length_m: 0.031
    num_links: 10
    mount_axial_stiffness_N_per_m: 10120.0
  sensor:
    accuracy_95_fraction: [0.0100, 0.0125, 0.0150]  # of full scale, at 95% (thesis 4.1.1)
    full_scale: [290.0, 145.0, 5.0]   # SI-145-5 calibration: F_z N, F_x N, T_y N m
    # resolution: the SI-145-5 figures 1/16 N, 1/16 N, 1/752 N m (the default), the noise std
    calibration_seed: 0               # which sensor: its calibration error, held over a campaign
    seed: 0
safety:                         # the safety stop every controller shares
  normal_N: 30.0
  shear_N: 30.0
  torque_Nm: 1.0
push:
  distance_m: 0.014
  duration_s: 4.0
  hold_s: 2.0

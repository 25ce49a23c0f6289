# The identified station: drake-clamp identify on diagrams/identify/thesis_targets.yaml
# (28 evaluations; misfit 182.2 at the defaults, 157.5 identified).
# Every field that differs from the thesis's defaults; use with --config.
#   servo_velocity_time_constant_s (station.arm.velocity_time_constant_s): 0.0127325 +- 0.13 in [0.01, 0.16]
#   joint_damping_ratio (station.arm.joint_damping_ratio): 0.324262 +- 1.1 in [0.3, 1.5]
#   joint_coulomb_friction_Nm (station.arm.joint_coulomb_friction_Nm): 0.83262 +- 0.51 in [0, 1]
#   mount_axial_stiffness_N_per_m (station.beam.mount_axial_stiffness_N_per_m): 11246 +- 1.2e+03 in [8096, 12144]
#   min_joint_move_rad (station.arm.min_joint_move_rad): 0.00474002 +- 0.0016 in [0.003, 0.005]
station:
  arm:
    joint_damping_ratio: 0.3242620769283909
    min_joint_move_rad: 0.0047400242964936385
    velocity_time_constant_s:
    - 0.012732513075603852
    - 0.012732513075603852
    - 0.0085944463260326
    joint_coulomb_friction_Nm:
    - 0.832619845547938
    - 0.832619845547938
    - 0.416309922773969
  beam:
    mount_axial_stiffness_N_per_m: 11245.978527844994

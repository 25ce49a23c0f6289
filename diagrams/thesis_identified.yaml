# The identified station: drake-clamp identify on diagrams/identify/thesis_targets.yaml
# (23 evaluations; misfit 182.2 at the defaults, 0.9931 identified).
# Every field that differs from the thesis's defaults; use with --config.
#   servo_velocity_time_constant_s (station.arm.velocity_time_constant_s): 0.0876385 +- 0.015 in [0.01, 0.16]
#   joint_damping_ratio (station.arm.joint_damping_ratio): 0.928764 +- 0.14 in [0.3, 1.5]
#   joint_coulomb_friction_Nm (station.arm.joint_coulomb_friction_Nm): 0.993919 +- 0.76 in [0, 1]
#   tool_contact_compliance_rad_per_Nm (station.arm.tool_contact_compliance_rad_per_Nm): 0.284577 +- 0.041 in [0, 0.3]
#   min_joint_move_rad (station.arm.min_joint_move_rad): 0.00405863 +- 0.00092 in [0.003, 0.005]
station:
  arm:
    joint_damping_ratio: 0.9287642221907707
    min_joint_move_rad: 0.004058630714235948
    velocity_time_constant_s:
    - 0.08763854313875988
    - 0.08763854313875988
    - 0.05915601661866292
    joint_coulomb_friction_Nm:
    - 0.99391921763983
    - 0.99391921763983
    - 0.496959608819915
    tool_contact_compliance_rad_per_Nm: 0.2845773590673833

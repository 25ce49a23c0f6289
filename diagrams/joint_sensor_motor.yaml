# The other placement of the joint sensor: on the motor side after the gearbox, before the
# joints' compliance (the default, "link", is after it; see ArmConfig.joint_sensor).
#   drake-clamp compare-stiffness --config diagrams/joint_sensor_motor.yaml
station:
  arm:
    joint_sensor: motor

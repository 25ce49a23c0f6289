# Algorithm 3 with Eq. 4.8's dtheta from the joint encoders, as the thesis words it (the
# default divides by the commanded moves; see StiffnessEstimator).
#   drake-clamp compare-stiffness --config diagrams/stiffness_encoder_angles.yaml
stiffness:
  angle_source: encoders

# Algorithm 3 with dtheta of Eq. 4.8 taken from the joint commands instead of the encoders
# (see StiffnessEstimator).  drake-clamp compare-stiffness --config this-file
stiffness:
  angle_source: commands

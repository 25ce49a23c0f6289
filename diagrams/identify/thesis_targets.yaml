# The thesis's identification (drake-clamp identify --targets diagrams/identify/thesis_targets.yaml).
# Declared before any fit: the free parameters with their plausible ranges and why, and the
# thesis's figures, each a fit or a validation target.  Only the fit targets enter the
# misfit; the validation targets are reported beside them (docs/identify.md).
#
# One candidate runs three simulations (one seeded trial each, Table 4.2's cells):
#   the heuristic at dF_z 1.03 N and at 0.67 N (dz from the base station's pilot gain),
#   Algorithm 3 (the scenario's stiffness.variant) at dF_z 1.00 N.
parameters:
  - name: servo_velocity_time_constant_s
    field: station.arm.velocity_time_constant_s
    scale: [1.0, 1.0, 0.675]        # the KA-58 wrist at 0.675 of the KA-75+ (0.027 / 0.04 s)
    range: [0.01, 0.16]
    log: true
    reason: >-
      Kinova publishes no velocity-loop bandwidth.  1 to 16 Hz (0.16 to 0.01 s on the
      KA-75+) spans harmonic-drive servos carrying an arm's inertia, from a soft loop to
      the loop rate a 100 Hz command stream can still use; the default 4 Hz is inside.
  - name: joint_damping_ratio
    field: station.arm.joint_damping_ratio
    range: [0.3, 1.5]
    reason: >-
      Of each servo about its joint inertia; unpublished.  From a position loop that
      overshoots visibly (0.3) to a clearly overdamped one (1.5); the default 0.7 is the
      usual tuning.
  - name: joint_coulomb_friction_Nm
    field: station.arm.joint_coulomb_friction_Nm
    scale: [1.0, 1.0, 0.5]          # the KA-58 wrist: half (half the rated torque)
    range: [0.0, 1.0]
    reason: >-
      Harmonic-drive friction left uncompensated by the servo (kinova-ros issue 423
      reports its effect, not its size): 0 to 1 N m on the KA-75+, the sizes the fidelity
      study spans (about 3% of the KA-75+'s rated 30.5 N m at the top).
  - name: tool_contact_compliance_rad_per_Nm
    field: station.arm.tool_contact_compliance_rad_per_Nm
    range: [0.0, 0.3]
    reason: >-
      The rotational compliance between the wrist and the contact that docs/fidelity.md
      names as the station's missing mechanism: the 3D-printed tool in the 3D-printed
      guide (thesis 3.1.1), a fit with clearance and a plastic insert, about a pivot at the
      contact (station.arm.tool_contact_pivot_m 0).  Unpublished.  From rigid (0, the
      default) to 0.3 rad/(N m) (3.3 N m/rad, under a hundredth of the arm's own 380 N m/rad at
      the tool): 2.6 degrees of play at the heuristic's 0.15 N m torque threshold, beyond
      which the thesis's "firm connection" between the tool and the guide would not hold.
      It replaces the mount's axial stiffness of the first identification, whose Morris
      effect on every target was 0.
  - name: min_joint_move_rad
    field: station.arm.min_joint_move_rad
    range: [0.003, 0.005]
    reason: >-
      Appendix B: a commanded change under about 0.005 rad produces no motion.  "About":
      down to 0.003 rad, the spread such a threshold has when read off a few trial moves;
      not above 0.005 rad, where Algorithm 3's 0.006 rad probes (stiffness.probe_move_rad)
      would not move a joint under the trial variation's +/- 0.001 rad.
targets:
  - name: heuristic_iterations_at_1.03N
    source: Table 4.2, without stiffness estimation, dF_z 1.03 +- 0.03 N (7 trials)
    role: fit
    run: heuristic
    increment_N: 1.03
    figure: iterations
    value: 47.42
    tolerance: 3.95                 # the seven trials' std
  - name: heuristic_correction_share_at_1.03N
    source: Table 4.2, without stiffness estimation, dF_z 1.03 N, N_c (% of N_i)
    role: fit
    run: heuristic
    increment_N: 1.03
    figure: correction_share_percent
    value: 75.30
    tolerance: 6.64
  - name: heuristic_iterations_at_0.67N
    source: Table 4.2, without stiffness estimation, dF_z 0.67 +- 0.09 N
    role: validation
    run: heuristic
    increment_N: 0.67
    figure: iterations
    value: 59.85
    tolerance: 7.49
  - name: heuristic_correction_share_at_0.67N
    source: Table 4.2, without stiffness estimation, dF_z 0.67 N, N_c (% of N_i)
    role: validation
    run: heuristic
    increment_N: 0.67
    figure: correction_share_percent
    value: 58.95
    tolerance: 5.15
  - name: stiffness_iterations_at_1.00N
    source: Table 4.2, with stiffness estimation, dF_z 1.00 N
    role: validation
    run: stiffness
    increment_N: 1.00
    figure: iterations
    value: 11.42
    tolerance: 0.53

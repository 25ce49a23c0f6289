"""The controllers' sections of a scenario: the scripted push, the safety stop every
controller shares, the two controlled interactions (heuristic, stiffness-based), the
replays of a learned map, the GP pose map and its active learning, and the admittance
baseline.  Defaults are the thesis's (chapters 3-5) where it gives them.
"""


# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass

from drake_clamp.scenario.fields import (PER_CHANNEL, ScenarioError, choice, flag, integer,
                                         non_negative, positive, signed)
from drake_clamp.scenario.station_sections import after_tare, check_on_panel

STIFFNESS_VARIANTS = ("joint_by_joint", "synchronized")
STIFFNESS_FILTERS = ("matrix", "elementwise")
STIFFNESS_STARTS = ("probes", "model")
START_POSES = ("kinematic", "map")
PRIOR_MEANS = ("zero", "kinematic", "loaded")  # pose_map.prior_mean
STOPPING_STDS = ("latent", "predictive")  # pose_map.stopping_std
AMPLITUDE_BOUNDS = ("tolerance_study", "none")  # pose_map.amplitude_bounds
SPATIAL_REGRESSORS = ("command", "measured")  # spatial_clamp.regressor
SPATIAL_INTERFACES = ("velocity", "position")  # spatial_clamp.interface
SPATIAL_CHANNELS = 6  # the spatial wrench's channels: F_x, F_y, F_z, T_x, T_y, T_z


@dataclass
class PushConfig:
    """The scripted push of the demo: the tool moves ``distance_m`` along its own axis
    (through the Jacobian at the initial pose), ramped over ``duration_s``, then holds.

    ``start_s``: when the push starts, s of simulated time; 0.3 s is 0.2 s after the
    sensor's tare (``station.sensor.tare_time_s``, 0.1 s), so the tare sees the unloaded
    tool.  It must come after the tare, which would take away any force applied before it.

    ``stop_at_limits``: the push stops at the shared ``safety`` limits, as every controlled
    run does.  On by default: it is the arm pushing on the workpiece like any other run,
    and the uncorrected push shows the growth of F_x and T_y up to a limit as well as past
    it; the defaults' push would reach T_y 1.885 N m, so it stops on T_y at the 1.0 N m
    limit.  Off, it runs the whole push without them (the sensor's saturation still stops
    it), as the studies of the push's own physics do, and says so.
    """

    distance_m: float = non_negative(0.014)
    duration_s: float = positive(4.0)
    hold_s: float = non_negative(2.0)
    start_s: float = non_negative(0.3)
    stop_at_limits: bool = flag(True)

    def check(self, scenario, prefix: str) -> None:
        after_tare(scenario, f"{prefix}start_s", self.start_s)


@dataclass
class SafetyConfig:
    """The process limits every controlled run stops at (its safety stop), one set for all.

    If a measured channel passes its limit in any command period after the sensor's tare,
    the run ends at that sample, whatever drives the arm (the interaction controllers, map
    replays, admittance, map + admittance, the spatial clamp, the push): one ``SafetyStop``
    (``drake_clamp.systems.safety``) in every run (``experiments.runner.run_station``), and
    the run reports it (``stopped_on_safety``, ``safety_channel``, ``saturated_channels``;
    an interaction fails with the limit as its ``failure_reason``).  The thesis gives no
    such limits; these are ours.  Every channel the station reads is bounded:

    * ``normal_N``: F_z above it; 30 N, about 3 times the target normal force.
    * ``shear_N``: |F_x| (and |F_y| on the six-axis wrench) above it; 30 N, 4 times
      chapter 4's shear threshold (7.5 N).
    * ``torque_Nm``: |T_y| (and |T_x|) above it; 1.0 N m, 6.7 times chapter 4's torque
      threshold (0.15 N m).
    * ``torque_z_Nm``: |T_z|, the torque about the tool's axis (the six-axis wrench only),
      above it; 2.5 N m.  No controller corrects T_z (it is free), so its limit is looser
      than ``torque_Nm``'s, but it is half the Mini45's 5 N m T_z range (ATI's SI-145-5
      calibration, ``station.sensor.full_scale``): the run stops before the sensor
      saturates, and before a tool twisting on the workpiece's surface can scuff it.
    * ``normal_floor_N``: F_z below it, once the run has been in contact (F_z above
      ``normal_floor_N + normal_floor_margin_N``): the tool has left the workpiece.  0.25 N
      is four standard deviations of the sensor's F_z noise (its resolution, 1/16 N), so
      the noise of a clamp held at any force the controllers aim for never reads below it,
      and under it a contact cannot be told from none; the drill's hold (10.7 N at its
      lowest, through the breakthrough under the foot) stays above it.  0 turns it off.
    * ``normal_floor_margin_N``: 4.75 N, how far above the floor F_z must have been for
      the run to count as clamping (the floor arms at 5 N, half the thesis's 10 N target).
      Measured: with 1.0 N (arming at 1.25 N) the floor ended 6 of chapter 5's 44
      stiffness-based measurements at 1.6-2.5 N, where one correction gives back up to the
      whole force built so far (F_z 0.00-0.24 N) on a tool that is still seated
      (docs/chapter5.md); a run that has built half its clamp force and then loses it to
      under 0.25 N has lost its contact.

    All are well inside the Mini45's calibrated range (290 N F_z, 145 N F_x, F_y, 5 N m
    torques): so that a correction can still recover from a transient but a run that
    shears or twists the workpiece without bound stops.  Beyond them the sensor saturates
    (``station.sensor.full_scale``), which stops any run, limits or not.  A target at or
    above ``normal_N`` is refused by validation.
    """

    normal_N: float = positive(30.0)
    shear_N: float = positive(30.0)
    torque_Nm: float = positive(1.0)
    torque_z_Nm: float = positive(2.5)
    normal_floor_N: float = non_negative(0.25)
    normal_floor_margin_N: float = positive(4.75)

    def check(self, scenario, prefix: str) -> None:
        if self.normal_floor_N + self.normal_floor_margin_N >= self.normal_N:
            raise ScenarioError(f"{prefix}normal_floor_N",
                                f"{self.normal_floor_N} N plus normal_floor_margin_N "
                                f"({self.normal_floor_margin_N} N) is not below normal_N "
                                f"({self.normal_N} N)")


@dataclass
class InteractionConfig:
    """What both controlled interactions share (``HeuristicConfig``, ``StiffnessConfig``).

    ``target_normal_force_N``: the goal F_z, N; the thesis's 10 N.
    ``shear_threshold_N``, ``torque_threshold_Nm``: the bands |F_x| (N) and |T_y| (N m)
    that a correction keeps the wrench in; chapter 4's 7.5 N and 0.15 N m, which the thesis
    derived from the robot's own minimum joint move (section 4.1.2).  Each must be below
    its ``SafetyConfig`` limit, and the target below ``safety.normal_N``.
    ``settle_s``: how long, s, each move waits before the sensor is read, long enough for a
    move's transient to die out (``learn_wrench.png`` shows it); 1.2 s is chosen so that a
    heuristic step lasts about as long as the thesis's 1.4 s (280 s for about 200 steps).
    ``start_s``: when the interaction starts, s of simulated time; 0.3 s is 0.2 s after the
    sensor's tare (0.1 s), which it must follow (the tare would take away a force applied
    before it).  ``max_steps``: the number of steps (each class its own default) after
    which a run that has not converged ends as failed.
    ``max_duration_s``: the cap on one interaction's simulated time, s, the backstop behind
    ``max_steps``; 1500 s is about five times the thesis's 280 s learning run and longer
    than 600 heuristic steps of about 1.4 s take, so normally ``max_steps`` ends a stuck run
    first.
    """

    target_normal_force_N: float = positive(10.0)
    shear_threshold_N: float = positive(7.5)
    torque_threshold_Nm: float = positive(0.15)
    settle_s: float = positive(1.2)
    start_s: float = non_negative(0.3)
    max_steps: int = integer(600, minimum=1)
    max_duration_s: float = positive(1500.0)

    def check(self, scenario, prefix: str) -> None:
        safety = scenario.safety
        if self.target_normal_force_N >= safety.normal_N:
            raise ScenarioError(f"{prefix}target_normal_force_N",
                                f"{self.target_normal_force_N} N is not below the safety limit "
                                f"safety.normal_N = {safety.normal_N} N")
        for name, threshold, limit in (
                ("shear_threshold_N", self.shear_threshold_N, safety.shear_N),
                ("torque_threshold_Nm", self.torque_threshold_Nm, safety.torque_Nm)):
            if threshold >= limit:
                raise ScenarioError(prefix + name, f"{threshold} is not below its safety limit {limit}")
        after_tare(scenario, f"{prefix}start_s", self.start_s)


@dataclass
class HeuristicConfig(InteractionConfig):
    """The heuristics-based controlled interaction (Algorithms 1/2, thesis 3.1.2 and 4.1.2).

    Defaults: target 10 N, dz = 2 mm, eps = 0.005 rad, mu = 1 mm (chapter 3) with chapter 4's
    thresholds |F_x| 7.5 N and |T_y| 0.15 N m, which the thesis derived from the robot's own
    minimum joint move (section 4.1.2).  Chapter 3's thresholds (2 N, 0.05 N m) are
    ``diagrams/heuristic_chapter3.yaml``: when one torque correction (eps) changes T_y by
    more than the width of the 0.1 N m band, Algorithm 2 limit-cycles there until
    ``max_steps`` ends the run as failed (docs/chapter3.md gives the figures and the command).
    Each move travels at the joint speed limits and then waits ``settle_s`` before the sensor
    is read (``InteractionConfig`` has the shared fields).  The safety stop is
    ``SafetyConfig``'s; ``max_steps`` (600, three times the thesis's about 200 steps) stops
    a run that does not converge.
    """

    increment_m: float = positive(0.002)
    correction_angle_rad: float = positive(0.005)
    correction_distance_m: float = positive(0.001)
    max_steps: int = integer(600, minimum=1)


@dataclass
class StiffnessConfig(InteractionConfig):
    """The stiffness-estimation based controlled interaction (Algorithm 3, thesis 4.1.3).

    ``probes_per_joint``: the initialization (Table 4.1's procedure) moves each joint by
    ``probe_move_rad`` (the minimum move plus the largest spread a joint's deadband may have,
    ``TrialVariationConfig``, so that a probe always moves its joint) forward and back this
    many times.  The matrix filter fits K_m to the probes by least squares, for which one
    pair per joint (six moves, three residual degrees of freedom) is enough: Table 4.2 in
    docs/chapter4.md measured six probes as accurate as twelve (relative error 0.010 against
    0.010 after them, the same iterations and successes at every increment) and 7 s faster,
    so the default is 1; the elementwise filter takes each element's spread over its
    joint's probes as its sigma^2.  ``min_measured_move_rad``:
    a record gives a joint's column a measurement only if that joint's sensed angle changed
    at least this much, so the filter never divides by a near-zero change (or by a command
    that the minimum-move deadband held).  It is 40% of the minimum move, not all of it: on
    a link-side sensor a commanded move shows smaller than itself, because the joints are
    compliant and coupled through the welded workpiece.  ``variance_floor``: the smallest sigma^2 per row (F_z, F_x, T_y), for
    probes that happen to agree.  ``max_condition``, ``max_joint_step_rad``: the guard on
    K^-1 (see ``stiffness_moves``).  ``final_margin_N``: the running force target is capped at
    the goal plus this margin, so the last increment stops near the goal instead of
    overshooting it by a whole increment (uncapped, 1.5 N increments pushed F_z past the
    safety limit), yet still asks enough to cross it.  Timing, target and thresholds are
    ``InteractionConfig``'s, safety stop ``SafetyConfig``'s; ``max_steps`` (increments and
    corrections together) is 200 here.

    ``variant``: ``"joint_by_joint"`` is Algorithm 3 as written: each joint's share of an
    increment is applied and recorded in turn, so that each record measures one column of
    K_m (Eq. 4.8).  ``"synchronized"`` is ours: the whole K^-1 move of an increment is
    applied to all joints as one synchronized move, which avoids the shear of one joint's
    share moving alone.  The default is ``"synchronized"`` because under the shared safety
    limits (``SafetyConfig``) the as-written variant trips the shear limit in its first
    increments on the thesis's beam (``drake-clamp compare-stiffness`` runs and reports both).

    ``filter`` (``drake_clamp.learning.kalman``): ``"matrix"`` (ours, the default) is one
    Kalman filter over the nine elements, updated by every recorded move (probes,
    increments, corrections, in either variant) through dW = K dtheta with the sensed change
    of all three joints; ``"elementwise"`` is the thesis's per-element filters (Eqs.
    4.10-4.17), which learn only from moves commanded on one joint (in the synchronized
    variant: none after the probes) and attribute the wrench change to that joint alone.
    On this station a commanded move of one joint moves the others by up to 90% as much
    (they are coupled through the workpiece), so that attribution is far off.

    ``process_noise_per_N`` (matrix filter): the random walk of the estimate, per row
    [F_z, F_x, T_y], as a fraction of the row's norm per newton of F_z change.  Measured on
    the station: the true K_m (``reference_joint_stiffness``) along a clamping to 10 N on the
    thesis's beam changes by these fractions per newton (the beam's tip turns with the load,
    and the tool-frame wrench turns with it), ``examples/stiffness_drift.py`` prints them.

    ``start``: ``"probes"`` (Algorithm 3: the initialization probes, ``probes_per_joint``)
    or ``"model"`` (no probes: the workpiece's nominal stiffness through the arm's
    kinematics, ``ClampStation.nominal_joint_stiffness``, with a prior standard deviation of
    ``prior_relative_std`` of each row's norm on every element; matrix filter only).  The
    model was 2-11% off the true K_m (Frobenius, per row at most 11%) on the thesis's beam
    and on 4 mm and 335 mm variants, for either joint sensor; 0.2 covers that twice.
    """

    normal_force_increment_N: float = positive(1.0)
    final_margin_N: float = positive(0.5)
    variant: str = choice(STIFFNESS_VARIANTS, "synchronized")
    probe_move_rad: float = positive(0.006)
    probes_per_joint: int = integer(1, minimum=1)
    min_measured_move_rad: float = positive(0.002)
    variance_floor: list[float] = positive(factory=lambda: [1.0, 1.0, 1e-4], length3=PER_CHANNEL)
    max_condition: float = positive(1e6)
    max_joint_step_rad: float = positive(0.05)
    max_steps: int = integer(200, minimum=1)
    filter: str = choice(STIFFNESS_FILTERS, "matrix")
    process_noise_per_N: list[float] = non_negative(
        factory=lambda: [0.09, 0.002, 0.02], length3=PER_CHANNEL)
    start: str = choice(STIFFNESS_STARTS, "probes")
    prior_relative_std: float = positive(0.2)

    def check(self, scenario, prefix: str) -> None:
        super().check(scenario, prefix)
        if self.start == "model" and self.filter != "matrix":
            raise ScenarioError(f"{prefix}start", "'model' needs filter: matrix (the thesis's "
                                "elementwise filter starts from its probes)")
        variation = scenario.variation
        # The bound below reads the variation's spread: report a bad spread as its own.
        variation.check(scenario, "variation.")
        largest_deadband = scenario.station.arm.min_joint_move_rad + \
            (variation.min_joint_move_spread_rad if variation.enabled else 0.0)
        if self.probe_move_rad < largest_deadband - 1e-12:
            raise ScenarioError(f"{prefix}probe_move_rad",
                                f"{self.probe_move_rad} rad is below the largest minimum "
                                f"joint move ({largest_deadband:.4g} rad, with the trial variation): "
                                "a probe would not move its joint")


@dataclass
class ReplayConfig:
    """Replaying a learned pose map from a sigmoid force profile (thesis 3.1.3-3.2).

    ``speeds``: factors s that divide the time scale, 1x = the learning run's duration; the
    sweep stops at the first unacceptable speed.  Acceptable (thesis 3.2): |F_x| and |T_y|
    within twice the learning thresholds throughout (``HeuristicConfig``; 4 N and 0.1 N m
    for chapter 3's, 15 N and 0.3 N m for chapter 4's, which are also chapter 5's replay
    limits), and F_z over the last second of the hold within ``final_force_tolerance`` of
    the target.  Chapter 3's own thresholds (2 N, 0.05 N m) give the thesis's replay limits
    ``thesis_shear_limit_N`` (4 N) and ``thesis_torque_limit_Nm`` (0.1 N m); every replay is
    judged against both sets.  ``location_offset_m`` is appendix A's altered configuration
    (the contact 2.5 mm towards the mount).

    What a replay commands: a map holds angles of the station's joint sensor
    (``ArmConfig.joint_sensor``), and the replay tracks them on that sensor through the
    velocity interface, v = dTheta/dt + ``tracking_gain_per_s`` (Theta_ref(t) - theta_sensed),
    with Theta_ref(t) = theta_start + Theta(F_d(t)) - Theta(F_0): the map's velocity as
    feed-forward, and a slow joint-space correction (1/gain = 0.5 s, far below the arm's
    and the actuator's bandwidth) so that the sensor ends at the map's angles whatever the
    joints' compliance does to the motor-side motion.  Gain 0 is the thesis's pure
    feed-forward velocity replay.

    ``start_pose``: where the robot is when the tool and guide are connected.
    ``"kinematic"``: at the exact inverse-kinematics pose on the true guide, so only the
    map's dTheta/dF reaches the robot.  ``"map"``: at the map's own prediction
    Theta(F_0, X_w); the connection is then made quasi-statically: after the sensor's tare
    the servo moves from the seated pose to the predicted one over ``connection_s`` (a
    cosine velocity profile), loading the beam as bolting a misplaced tool would, and those
    forces count against the limits.  The profile starts after the connection in both cases.
    ``start_s``: when the replay starts (s of simulated time), after the sensor's tare.

    ``thesis_max_speed``: the fastest speed factor the thesis replayed (dimensionless, a
    factor of 1x); 4 because appendix A's speeds and the thesis's joint-velocity plot stop
    at 4x, so comparisons with the thesis go up to it and speeds beyond are our extension.
    """

    speeds: list[float] = positive(factory=lambda: [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128],
                                   at_least_one="speed factor")
    final_force_tolerance: float = positive(0.10)
    hold_s: float = positive(3.0)
    start_s: float = non_negative(0.3)
    sigmoid_steepness: float = positive(10.0)
    loess_frac: float = positive(0.6666666666666666)
    location_offset_m: float = non_negative(0.0025)
    thesis_shear_limit_N: float = positive(4.0)
    thesis_torque_limit_Nm: float = positive(0.1)
    start_pose: str = choice(START_POSES, "kinematic")
    connection_s: float = non_negative(1.0)
    tracking_gain_per_s: float = non_negative(2.0)
    thesis_max_speed: float = positive(4.0)

    def check(self, scenario, prefix: str) -> None:
        after_tare(scenario, f"{prefix}start_s", self.start_s)


@dataclass
class PoseMapConfig:
    """The GP pose map and its active learning (thesis chapter 5, section 5.2).

    Candidate set S: ``first_location_m`` to ``last_location_m`` every ``location_step_m``
    (315-415 mm, 11 locations); each measured by the stiffness-based interaction in
    ``normal_force_increment_N`` steps (0.5 N) to the stiffness target; ``epsilon_rad``
    (0.01 rad) and ``max_measurements`` (M = 11) stop Algorithm 4, from the
    ``min_measurements_to_stop``-th measurement on (2, Algorithm 4's own loop: see
    ``chapter5``).  Replays at the unmeasured ``replay_location_m`` (360 mm, an evaluation
    location: never a candidate, so no map of either strategy has measured it; it was 355 mm,
    a candidate, and active learning's fourth location) use the map of
    ``replay_measurements`` (J = 4) locations;
    1x is a sigmoid of ``measurement_duration_s`` (93 s, section 5.2.2), acceptable while
    |F_x| < ``shear_limit_N`` (15 N) and |T_y| < ``torque_limit_Nm`` (0.3 N m) and F_z ends
    within ``replay.final_force_tolerance`` of the target.

    The true error of a map is scored on ``evaluation_locations_m``: fixed locations, none
    of them a candidate (by default the midpoints 320, 330, ..., 410 mm between them), each
    measured by its own stiffness-based interaction for the ground truth and never used for
    training, the same set for both strategies and every J.

    The truth the maps are scored on is noise-free: at each evaluation location the same
    interaction without sensor noise and without trial variation (``chapter5.truth_scenario``);
    the candidates the strategies learn from stay noisy and varied.

    ``prior_mean``: the GP's prior mean, ``zero`` (the thesis's zero-mean GP on the
    normalized angles), ``kinematic`` (the seated pose of the unloaded contact at X_w, from
    the arm's kinematics and the beam's nominal geometry) or ``loaded`` (that seat displaced
    by the nominal workpiece's deflection under F_z with zero shear and torque, solved for
    the angles the joint sensor reads: ``chapter5.loaded_pose``, a function of F_z and X_w);
    the GP models the residual.  ``loaded`` by default (beyond the thesis), and
    ``drake-clamp fit``, ``next-location`` and ``trajectory`` (through the map file) use the
    same field: both are known without a measurement.  The seat is curved in X_w (the elbow
    turns from 2.4 to 1.9 rad over the candidates), and under load the beam deflects about
    55 mm at 10 N at 415 mm, roughly as X_w^3, so about the seat the residual is 0.12-0.29
    rad at 10 N and two locations 100 mm apart interpolate it badly (logs at 315 and 415 mm,
    scored at 365 mm against the noise-free truth: max error 0.028 rad zero, 0.022
    kinematic, 0.004 loaded, and a max predicted std 0.045 / 0.021 / 0.0007 rad).  About the
    loaded pose only the model's own error is left to learn (0.003-0.006 rad at 10 N, the
    nominal beam against the station's; ``chapter5`` has the study and what it costs).

    ``stopping_std``: the std of Algorithm 4's sigma_bar (Eq. 5.11) and so of its stopping
    rule sigma_bar <= epsilon: ``latent`` (Eq. 5.7, the thesis's: the std of the map's mean)
    or ``predictive`` (of a new measurement in a new trial: the latent variance plus the
    fitted white noise, Eq. 5.4's sigma^2, and, with ``per_trial_offset``, a new trial's
    offset).  ``predictive`` by default, chosen by measured coverage: over the zero world and
    three drawn worlds (docs/chapter5.md) the latent std, even with the per-trial term,
    covered the noise-free truth at 2 sigma in only 37-72% of the evaluation points for
    J = 2..7 (with one trial a location, the trial offsets absorb each location's residual
    and the map claims 0.1-2 mrad where it is 4-9 mrad off), the predictive std in 88-100%
    (``drake_clamp.learning.active``).  ``drake-clamp next-location`` uses the field too.

    The honest map (issue 29; ``drake_clamp.learning.active``): ``per_trial_offset`` (true)
    gives every measurement a per-trial offset term, so that a trial's correlated variation
    is not averaged away as white noise; ``amplitude_bounds``: ``tolerance_study`` (the
    default) bounds each joint's residual amplitude by the prior mean's largest error over
    the worlds ``tolerance_study_seeds`` draws (reserved: never evaluated) and the
    per-trial offset's amplitude by the trial variation's sizes (``chapter5.gp_bounds``),
    ``none`` leaves both to maximum likelihood.  Today's map before issue 29:
    ``per_trial_offset: false``, ``amplitude_bounds: none``, ``stopping_std: predictive``.

    ``world_seeds``: the drawn worlds (``station.world.tolerances: published``, one per seed)
    that ``drake-clamp pose-map`` runs beside the zero-tolerance world (``[]``: that world
    alone); they must be disjoint from ``tolerance_study_seeds``.  ``replay_worlds``: the
    replays in the zero-tolerance world alone (``zero``, the default: the replays take most
    of a world's time, and the campaign must fit the demo's 15 minutes) or in every world
    (``all``).  ``compare_priors``: also learn about every ``prior_mean`` in every world
    (learning only, for the true error against J of every prior; about half a world's
    learning time).
    """

    first_location_m: float = positive(0.315)
    last_location_m: float = positive(0.415)
    location_step_m: float = positive(0.010)
    normal_force_increment_N: float = positive(0.5)
    epsilon_rad: float = positive(0.01)
    max_measurements: int = integer(11, minimum=1)
    replay_location_m: float = positive(0.360)
    replay_measurements: int = integer(4, minimum=1)
    measurement_duration_s: float = positive(93.0)
    replay_speeds: list[float] = positive(factory=lambda: [1, 2, 4, 8, 16, 32, 64, 128, 256, 512],
                                          at_least_one="speed factor")
    shear_limit_N: float = positive(15.0)
    torque_limit_Nm: float = positive(0.3)
    evaluation_locations_m: list[float] = positive(
        factory=lambda: [round(0.320 + 0.010 * k, 6) for k in range(10)],
        at_least_one="location (the true error is scored there)")
    prior_mean: str = choice(PRIOR_MEANS, "loaded")
    stopping_std: str = choice(STOPPING_STDS, "predictive")
    per_trial_offset: bool = flag(True)
    amplitude_bounds: str = choice(AMPLITUDE_BOUNDS, "tolerance_study")
    tolerance_study_seeds: list[int] = integer(
        minimum=0, factory=lambda: list(range(1000, 1016)))
    world_seeds: list[int] = integer(minimum=1, factory=lambda: [1, 2, 3])
    min_measurements_to_stop: int = integer(2, minimum=1)
    replay_worlds: str = choice(("all", "zero"), "zero")
    compare_priors: bool = flag(True)

    def candidate_locations_m(self) -> list[float]:
        """The candidate set S: first to last location every step (m, rounded to 1 um)."""
        n = int(round((self.last_location_m - self.first_location_m) / self.location_step_m)) + 1
        return [round(self.first_location_m + k * self.location_step_m, 6) for k in range(n)]

    def check(self, scenario, prefix: str) -> None:
        candidates = self.candidate_locations_m()
        shared = [x for x in self.evaluation_locations_m
                  if any(abs(x - c) < 1e-6 for c in candidates)]
        if shared:
            raise ScenarioError(f"{prefix}evaluation_locations_m",
                                f"{', '.join(f'{x:g}' for x in shared)} m "
                                f"{'is' if len(shared) == 1 else 'are'} among the candidates; "
                                "the evaluation set must be disjoint from the candidates "
                                f"({self.first_location_m:g}-{self.last_location_m:g} m "
                                f"every {self.location_step_m:g} m)")
        if any(abs(self.replay_location_m - c) < 1e-6 for c in candidates):
            raise ScenarioError(f"{prefix}replay_location_m",
                                f"{self.replay_location_m:g} m is a candidate, so a map may have "
                                "measured it; the replays are at a location never measured "
                                "(take one of evaluation_locations_m)")
        shared = sorted(set(self.world_seeds) & set(self.tolerance_study_seeds))
        if shared:
            raise ScenarioError(f"{prefix}world_seeds",
                                f"{shared} also in tolerance_study_seeds: the worlds that set "
                                "the GP's bounds must not be the worlds it is evaluated on")



@dataclass
class AdmittanceConfig:
    """The admittance-control baseline (``drake_clamp.systems.admittance``): what a
    practitioner would run (ros2_control's admittance_controller, FZI's
    cartesian_controllers) on the arm's velocity interface.  Per tool axis k in
    (z, x, theta_y): M_k dv_k/dt + D_k v_k + K_k x_k = -e_k, with e = [F_z - F_d(t), F_x, T_y].
    The reference F_d(t) is the force profile of the run it serves (``compare-control``: the
    case's sigmoid, as the replays').

    ``bandwidth_rad_per_s``: omega of the tuning rule (``admittance_gains``): each axis is
    tuned once, critically damped at omega on its own contact stiffness k_k
    (M_k = k_k / omega^2, D_k = 2 k_k / omega).  4 rad/s is about 1 / (4 x the loop's lag):
    0.01 s command latency + 0.04 s motor velocity lag + 0.01 s F/T sample period = 0.06 s.
    The loop then keeps a gain margin of about 13 dB even for the faster of the modes the
    z-theta_y coupling makes, enough for the beam up to 2.5 times stiffer at 315 mm than at
    the 415 mm where the stiffness is identified.
    ``spring_stiffness``: K_k per axis [z N/m, x N/m, theta_y N m/rad]; 0 (the default for
    all three) makes an axis pure force tracking (F_z to F_d, F_x and T_y to 0); K_k > 0
    makes it yield, settling at e_k = -K_k x_k instead of e_k = 0.
    ``start_s``: when the controller starts, s of simulated time; 0.3 s as the other
    controllers, after the sensor's tare (0.1 s), which it must follow: a command before
    the tare would load the sensor while it tares, and that force is tared away.
    """

    bandwidth_rad_per_s: float = positive(4.0)
    spring_stiffness: list[float] = non_negative(factory=lambda: [0.0, 0.0, 0.0],
                                                 length3=PER_CHANNEL)
    start_s: float = non_negative(0.3)

    def check(self, scenario, prefix: str) -> None:
        after_tare(scenario, f"{prefix}start_s", self.start_s)



@dataclass
class SpatialClampConfig:
    """The stiffness-based clamp on the spatial station (``systems.spatial_stiffness``:
    Algorithm 3 on six joints and the six-axis wrench; docs/spatial.md, "Clamping on the
    spatial station").  Thresholds and target are issue 22's (10 N; |F_x|, |F_y| 7.5 N and
    |T_x|, |T_y| 0.15 N m); timing is the planar ``stiffness`` section's.  The drill's clamp
    is this section with the ``drill`` section's ``target_normal_force_N``.

    ``probe_move_rad``: 0.0004 rad, the first round's probe: the largest whose settled wrench
    stays within the thresholds at the three panel locations (seated, joint 1's probe pushes
    the tool across the panel's stiff membrane, 13.8 N of F_y per mrad).  So small a probe
    leaves the weak joints' columns in the sensor's noise, so the later rounds
    (``probes_per_joint`` pairs in all) are sized by the first round's estimate
    (``probe_amplitudes``): each joint's largest response ``probe_response_fraction`` of the
    thresholds, at most ``probe_max_rad`` (the arm's 0.005 rad deadband, so that a probe
    never has to be larger than a move).
    ``min_measured_move_rad``: a move updates the filter only if some joint changed at least
    this much.  ``max_joint_step_rad``: the largest joint change of one move; ``damping``:
    the damped least squares' lambda as a fraction of K's largest singular value.
    ``process_noise_per_N``, ``sensor_noise_std``: per channel [F_x, F_y, F_z, T_x, T_y,
    T_z], the filter's random walk per newton of F_z change and the sensor's resolution.
    ``max_steps``: increments and corrections after which a run ends as failed;
    ``torque_z_cap_Nm``: the bound on the predicted T_z of a move under a deadband, 2 N m:
    below the shared safety stop's ``safety.torque_z_Nm`` (2.5 N m), so that no planned move
    reaches the stop (``check`` refuses a cap at or above it).
    ``regressor``: ``"command"`` (dW regressed on the controller's own command) or
    ``"measured"`` (on the joint sensors' change, as the thesis's Algorithm 3);
    ``systems.spatial_stiffness``'s docstring says why the command is the default.
    ``interface``: the arm interface ``run_spatial_clamp`` builds the station with.
    ``"velocity"`` (the default) streams each move as joint velocities at
    100 Hz (``systems.velocity_stream``), which the arm's 0.005 rad minimum move
    (``station.arm.min_joint_move_rad``, a property of its position commands) does not
    touch; ``"position"`` sends the moves as position commands, through that minimum move
    (with it on, the clamp fails on the panel: one joint's smallest move is ~24 N of shear).
    The joints' speed and acceleration limits and the velocity deadband are the station's
    (``station.arm``).
    """

    target_normal_force_N: float = positive(10.0)
    normal_force_increment_N: float = positive(1.0)
    final_margin_N: float = positive(0.5)
    shear_threshold_N: float = positive(7.5)
    torque_threshold_Nm: float = positive(0.15)
    settle_s: float = positive(1.2)
    start_s: float = non_negative(0.3)
    probe_move_rad: float = positive(0.0004)
    probes_per_joint: int = integer(2, minimum=1)
    probe_response_fraction: float = positive(0.5)
    probe_max_rad: float = positive(0.005)
    min_measured_move_rad: float = non_negative(0.0002)
    max_joint_step_rad: float = positive(0.03)
    damping: float = positive(1e-3)
    process_noise_per_N: list[float] = non_negative(factory=lambda: [0.0] * SPATIAL_CHANNELS)
    sensor_noise_std: list[float] = non_negative(factory=lambda: [0.0] * SPATIAL_CHANNELS)
    max_steps: int = integer(100, minimum=1)
    torque_z_cap_Nm: float = positive(2.0)
    regressor: str = choice(SPATIAL_REGRESSORS, "command")
    interface: str = choice(SPATIAL_INTERFACES, "velocity")

    def check(self, scenario, prefix: str) -> None:
        InteractionConfig.check(self, scenario, prefix)  # the target and thresholds below
        # the safety limits, the start after the tare
        for name in ("process_noise_per_N", "sensor_noise_std"):
            if len(getattr(self, name)) != SPATIAL_CHANNELS:
                raise ScenarioError(prefix + name, f"must list {SPATIAL_CHANNELS} values: "
                                    "F_x, F_y, F_z, T_x, T_y, T_z")
        if self.probe_max_rad < self.probe_move_rad:
            raise ScenarioError(prefix + "probe_max_rad",
                                f"{self.probe_max_rad} rad is below probe_move_rad "
                                f"({self.probe_move_rad} rad)")
        if self.torque_z_cap_Nm >= scenario.safety.torque_z_Nm:
            raise ScenarioError(prefix + "torque_z_cap_Nm",
                                f"{self.torque_z_cap_Nm} N m is not below the safety stop's "
                                f"safety.torque_z_Nm ({scenario.safety.torque_z_Nm} N m): a "
                                "planned move would reach the stop")


DRILL_CLAMPS = ("spatial", "map")  # drill.clamp: how the drill's clamp gets to its target


@dataclass
class DrillConfig:
    """Clamp, then drill, on the spatial station's panel (``drake-clamp drill``;
    ``experiments.drill_through``; docs/spatial.md, "Clamp, then drill").

    The drill (``physics.cutting``: ISCAR's formulas, Kienzle k_c1 = 800 N/mm^2 and
    m_c = 0.25 for wrought aluminium): ``diameter_m``, ``point_angle_deg``,
    ``spindle_speed_rpm``; it goes through the panel (``station.spatial.panel.thickness_m``).
    Its slide feeds at ``feed_rate_m_per_s`` from ``gap_m`` above the surface,
    ``settle_s`` after the clamp finishes.  2.54 mm/s at 6000 rpm is 0.0254 mm/rev
    (0.001 in/rev), the low end of a tool maker's drilling feeds for light metals with drills
    of 1/8 in or less (``cutting.catalogue_feed_range_m``): with a 0.5 mm drill, 8.5 N of
    thrust.  The smallest catalogue feed with the smallest drill the MICO holds at a clamp
    force the shared safety stop allows (docs/spatial.md, "Clamp, then drill").
    The breakthrough (``systems.breakthrough``): detected once the spindle's torque has
    reached ``breakthrough_arm_fraction`` of the catalogue's full cut and fallen to
    ``breakthrough_release_fraction`` of its peak; then the slide feeds ``overtravel_m``
    further and retracts at ``retract_rate_m_per_s``; the run ends ``after_exit_s`` after it
    is back.  The clamp: the ``spatial_clamp`` section to ``target_normal_force_N`` (its
    thresholds: 7.5 N, 0.15 N m), 20 N: the held clamp loses the whole thrust (8.5 N) and
    keeps 57% of it, above ``min_clamp_fraction`` (50%) with the thrust 18% over the model's.
    The foot seats with no force, and a clamp that probed there would pull it off: first a
    guarded approach (``systems.drill_rig.GuardedApproach``) advances the tool along its
    axis at ``approach_speed_m_per_s`` from the sensor's tare until F_z reaches
    ``preload_N`` (10 N, the thesis's clamp force: the foot's friction then holds 4.7 N of
    shear, above the probes' 3.75 N); the clamp starts ``approach_s`` after the tare.
    The locations: ``locations_x_m``, ``locations_y_m``, pairwise (x along the panel from its
    clamp, y across it).  ``admittance_gain_per_period``: the admittance's
    fraction of the error removed per 10 ms period (``systems.spatial_admittance``; 0.1 had
    a margin of 2 on the weld: 0.2 still held, 0.3 diverged; under the foot 0.05 put 10.7 N
    of shear on it at the exit at (375, 0) mm, 0.1 11.6 N).
    ``clamp`` (``DRILL_CLAMPS``): ``spatial``, the approach and the spatial clamp at every
    hole; ``map``, a panel map learned first on the drill's station (the slow spatial clamp
    under the foot, in ``pose_map.normal_force_increment_N`` steps to the target, at
    ``map_locations_x_m``, ``map_locations_y_m``, pairwise, none of them a hole), then at
    every hole its sigmoid to the target over ``pose_map.measurement_duration_s /
    map_replay_speed``, with no probes (the shear held, or tracked: ``map_shear_hold``);
    the map fitted on each run's poses nearest every ``map_fit_force_step_N`` (0.5 N: every
    settled pose; without the shear's hold, at (275, 0) mm the 2 N of
    ``panel_map.fit_force_step_N`` left the replay 10 N of shear, the foot at its friction
    cone, where every pose held it);
    ``map_compare_spatial``: also the spatial clamp at the same holes, for the cycle times
    side by side (docs/spatial.md, "From the map"); ``map_prior_only``: no learning run, the
    map the nominal model's alone (the plate prior through the nominal arm), to say what the
    learning adds; ``map_shear_hold``: while the map pushes, the admittance holds F_x, F_y
    at zero (through the nominal K's force rows, as it holds the drilling) and the map's
    profile runs feed-forward, untracked (the tracker on the sensed angles and the shear's
    hold pull the same joints to different poses: at (225, 25) mm both together overshot
    F_z to 22.6 N); off, the map's tracked profile alone, which the foot's friction left
    8.9 N of shear at (375, 0) mm (docs/spatial.md, "From the map")."""

    diameter_m: float = positive(0.0005)
    point_angle_deg: float = positive(118.0)
    spindle_speed_rpm: float = positive(6000.0)
    feed_rate_m_per_s: float = positive(0.00254)
    gap_m: float = non_negative(1e-4)
    overtravel_m: float = non_negative(2e-4)
    retract_rate_m_per_s: float = positive(0.01)
    breakthrough_arm_fraction: float = positive(0.5)
    breakthrough_release_fraction: float = positive(0.1)
    preload_N: float = positive(10.0)
    approach_speed_m_per_s: float = positive(0.002)
    approach_s: float = positive(4.0)
    settle_s: float = positive(1.0)
    after_exit_s: float = positive(1.0)
    target_normal_force_N: float = positive(20.0)
    min_clamp_fraction: float = positive(0.5)
    admittance_gain_per_period: float = positive(0.1)
    locations_x_m: list[float] = positive(factory=lambda: [0.375, 0.225, 0.175])
    locations_y_m: list[float] = signed(factory=lambda: [0.0, 0.025, -0.075])
    clamp: str = choice(DRILL_CLAMPS, "spatial")
    map_locations_x_m: list[float] = positive(factory=lambda: [0.175, 0.275, 0.375])
    map_locations_y_m: list[float] = signed(factory=lambda: [-0.025, 0.0, 0.025])
    map_replay_speed: float = positive(16.0)
    map_fit_force_step_N: float = positive(0.5)
    map_compare_spatial: bool = flag(True)
    map_prior_only: bool = flag(False)
    map_shear_hold: bool = flag(True)

    def check(self, scenario, prefix: str) -> None:
        for name in ("locations", "map_locations"):
            xs, ys = getattr(self, name + "_x_m"), getattr(self, name + "_y_m")
            if len(xs) != len(ys):
                raise ScenarioError(prefix + name + "_y_m", f"must list as many values as "
                                    f"{name}_x_m ({len(xs)})")
        for x, y in zip(self.map_locations_x_m, self.map_locations_y_m):
            check_on_panel(prefix + "map_locations_x_m", scenario.station.spatial.panel, x, y)
        if self.clamp == "map" and not self.map_prior_only:
            if not self.map_locations_x_m:
                raise ScenarioError(prefix + "map_locations_x_m",
                                    "must list at least one location to learn the map at")
            for x, y in zip(self.locations_x_m, self.locations_y_m):
                if any(abs(x - mx) < 1e-9 and abs(y - my) < 1e-9
                       for mx, my in zip(self.map_locations_x_m, self.map_locations_y_m)):
                    raise ScenarioError(prefix + "map_locations_x_m", (
                        f"({1e3 * x:g}, {1e3 * y:g}) mm is a drill hole (drill.locations_*): "
                        "the map clamps at holes it never measured"))
        if self.admittance_gain_per_period > 1.0:
            raise ScenarioError(prefix + "admittance_gain_per_period",
                                f"must be at most 1 (got {self.admittance_gain_per_period})")
        for name in ("breakthrough_release_fraction", "min_clamp_fraction"):
            if getattr(self, name) >= 1.0:
                raise ScenarioError(prefix + name, f"must be below 1 (got {getattr(self, name)})")
        if self.point_angle_deg >= 180.0:
            raise ScenarioError(prefix + "point_angle_deg",
                                f"must be below 180 (got {self.point_angle_deg})")
        for x, y in zip(self.locations_x_m, self.locations_y_m):
            check_on_panel(prefix + "locations_x_m", scenario.station.spatial.panel, x, y)


PANEL_PRIOR_MEANS = ("plate", "kinematic", "zero")


@dataclass
class PanelMapConfig:
    """The GP pose map over the panel's two dimensions (issue 31 item 2; docs/panel_map.md):
    ``drake-clamp panel-map`` on the spatial station.

    Candidates: the grid ``candidate_x_m`` x ``candidate_y_m`` (m, on the panel; the
    session's shared work region, 5 x 5 = 25 locations over x 175-375 mm, y -100-100 mm).
    Each is measured by the slow spatial clamp (``experiments.spatial_learn``: Algorithm 3 on
    six joints in ``pose_map.normal_force_increment_N`` steps to ``spatial_clamp``'s target);
    the truth is the same clamp at the same location without sensor noise.  ``epsilon_rad``
    and ``max_measurements`` stop Algorithm 4 (from the ``pose_map.min_measurements_to_stop``
    -th measurement on, as the planar map); ``random_seed``: the random strategy's draw;
    ``noise_seeds``: the sensor-noise seeds the study is repeated over, each a measurement
    set of its own; ``world_seeds``: the drawn worlds (``station.world.tolerances:
    published``, one per seed, ``scenario.world.draw_spatial_world``) the study is repeated
    on beside the scenario's own world, each with its own truth.
    ``location_length_scale_floor_m``: the floor of both location length scales (m), the
    panel's cell size (50 mm: the lattice's compliance is piecewise over cells, so no shorter
    wiggle is the model's).  The residual's and the per-trial offset's amplitude bounds are
    worked out from the nominal model (``experiments.panel_map.gp_bounds``).
    ``fit_force_step_N``: the map is fitted on each measurement's poses nearest every
    ``fit_force_step_N`` of F_z (2 N: 6 of its 20 poses), for a GP's cost grows as the cube
    of its samples (a fit of 25 locations' 500 poses took 117 s a joint set on this machine)
    and the pose is near linear in F_z on a linear panel; ``restarts``: the optimizer's
    restarts per joint.  ``max_measurements``: each strategy runs to this J (12), Algorithm
    4's M; a strategy that has not reached epsilon by then has no count.
    ``replay_x_m``, ``replay_y_m``: the locations (pairwise, m) of the replays from active
    learning's map where Algorithm 4 stopped (off the candidate grid, so never measured);
    ``replay_speeds``: their speed factors (1x = ``pose_map.measurement_duration_s``), in
    order until one is unacceptable (``[]``: no replays).
    The prior mean is ``plate`` (the nominal plate through the nominal arm,
    ``experiments.panel_map.plate_prior_mean``); ``compare_priors`` also learns about the
    others of ``PANEL_PRIOR_MEANS`` on the same measurements (learning only): ``kinematic``
    (the seated pose alone, what the unloaded kinematics know) and ``zero`` (the thesis's
    zero-mean GP on the normalized angles).
    ``prior_grid_step_m``: the grid (m) the prior mean is
    tabulated on over the candidates' span, interpolated between (bicubic)."""

    candidate_x_m: list[float] = positive(factory=lambda: [0.175, 0.225, 0.275, 0.325, 0.375])
    candidate_y_m: list[float] = signed(factory=lambda: [-0.100, -0.050, 0.0, 0.050, 0.100])
    epsilon_rad: float = positive(0.01)
    max_measurements: int = integer(12, minimum=1)
    random_seed: int = integer(0, minimum=0)
    noise_seeds: list[int] = integer(minimum=0, factory=lambda: [0])
    world_seeds: list[int] = integer(minimum=0, factory=list)
    location_length_scale_floor_m: float = positive(0.05)
    prior_grid_step_m: float = positive(0.025)
    replay_x_m: list[float] = positive(factory=lambda: [0.200, 0.250, 0.300, 0.350, 0.350])
    replay_y_m: list[float] = signed(factory=lambda: [-0.075, 0.025, -0.025, 0.075, -0.075])
    replay_speeds: list[float] = positive(factory=lambda: [8, 16, 32, 64])
    fit_force_step_N: float = positive(2.0)
    restarts: int = integer(1, minimum=0)
    compare_priors: bool = flag(True)

    def check(self, scenario, prefix: str) -> None:
        if len(self.replay_x_m) != len(self.replay_y_m):
            raise ScenarioError(prefix + "replay_y_m", f"must list as many values as "
                                f"replay_x_m ({len(self.replay_x_m)})")
        for x, y in zip(self.replay_x_m, self.replay_y_m):
            check_on_panel(prefix + "replay_x_m", scenario.station.spatial.panel, x, y)
            if any(abs(x - cx) < 1e-9 and abs(y - cy) < 1e-9 for cx in self.candidate_x_m
                   for cy in self.candidate_y_m):
                raise ScenarioError(prefix + "replay_x_m", f"({x}, {y}) m is a candidate: "
                                    "a replay is at a location no map may have measured")
        for name in ("candidate_x_m", "candidate_y_m"):
            values = getattr(self, name)
            if len(values) < 2 or any(b <= a for a, b in zip(values, values[1:])):
                raise ScenarioError(prefix + name, f"must list at least 2 increasing values "
                                    f"(got {values})")
        panel = scenario.station.spatial.panel
        for x in self.candidate_x_m:
            for y in self.candidate_y_m:
                check_on_panel(prefix + "candidate_x_m", panel, x, y)

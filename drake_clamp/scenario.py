"""Scenarios: every physical and algorithm parameter of drake-clamp, as dataclasses.

Defaults are the thesis's setup (``../shared/reference/thesis.txt``, sections 3.1.1, 4.1.1
and appendix B).  A scenario file is YAML with the same field names, loaded with Drake's
``pydrake.common.yaml.yaml_load_typed``; fields left out keep their defaults.  Units are in
the field names (SI unless the name says otherwise).

World frame of the station: x horizontal, from the robot towards the beam; z up; the arm's
joints and the beam's bending joints turn about y.  The beam stands on its mount at
x = ``beam.mount_x_m``, z = ``beam.mount_z_m`` and rises along +z.
"""


import dataclasses  # no "from __future__ import annotations": Drake's YAML reads the real types
import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed


class ScenarioError(ValueError):
    """A scenario value that cannot be used.  The message names the field and the reason."""

    def __init__(self, field_name: str, reason: str):
        super().__init__(f"scenario field '{field_name}': {reason}")
        self.field_name = field_name
        self.reason = reason


@dataclass
class BeamConfig:
    """The 6061-T6 aluminium cantilever and its mount (thesis 3.1.1).

    The beam bends about its thin axis (deflection along world x).  It is modelled as
    ``num_links`` rigid links between the clamp and the tool guide, joined by revolute
    springs of stiffness E*I/l placed at the link midpoints (the midpoint rule, which makes
    the chain's static tip deflection converge to Euler-Bernoulli as 1 - 1/(4 N^2)).
    N = 10 is 0.25% from Euler-Bernoulli by that rule, below the other modelling errors;
    more links cost wall time (``drake-clamp bench`` measures it).

    ``clamp_length_m``: the thesis measured 0.18 N/mm at 415 mm, but Euler-Bernoulli gives
    3EI/L^3 = 0.142 N/mm for the nominal section at L = 415 mm, and mount compliance can only
    make the beam softer.  We therefore read the thesis's distance as measured from the base
    of the mount, with the clamp holding the lowest 31 mm of the beam: the free length at
    X_w = 415 mm is 384 mm and 3EI/L^3 = 0.180 N/mm.

    ``mount_axial_stiffness_N_per_m``: the thesis's 10.12 N/mm along the beam axis.  The
    aluminium's own axial stiffness E*A/L is ~1e7 N/m, three orders of magnitude stiffer,
    so all of the axial compliance is the mount's: a prismatic spring along the beam axis.
    The mount is rigid in rotation (no rotational compliance is needed to meet the figures).

    ``mount_x_m``, ``mount_z_m``: the mount stands on a 160 mm pedestal, 227 mm in front of
    the robot's base axis, so that the tool meets the guide 0.30 m above the shoulder at
    X_w = 415 mm.  With all of the arm's compliance in its joints, a robot stiffer across the
    tool (6.30 N/mm) than along it (5.17 N/mm) needs the shoulder roughly below the tool
    tip: a vertical force then loads the shoulder little.  The arm stays folded (elbow 1.9
    rad at 415 mm, 2.4 rad at 315 mm), far from the stretched-out singularity that the tool's
    rotation during a clamping would otherwise reach.  ``ArmConfig`` says how the joint
    stiffnesses follow.

    ``damping_time_constant_s``: stiffness-proportional (Rayleigh) damping, d = tau * k on
    every bending and mount spring; 1e-3 s gives about 2% of critical damping on the first
    free-beam bending mode (44 rad/s), typical of a bolted aluminium structure.
    """

    youngs_modulus_Pa: float = 68.9e9
    density_kg_per_m3: float = 2700.0
    width_m: float = 0.0189
    thickness_m: float = 0.00315
    length_m: float = 0.600
    clamp_length_m: float = 0.031
    num_links: int = 10
    mount_x_m: float = 0.227
    mount_z_m: float = 0.160
    mount_axial_stiffness_N_per_m: float = 10120.0
    damping_time_constant_s: float = 1e-3
    guide_thickness_m: float = 0.005
    guide_mass_kg: float = 0.010

    @property
    def second_moment_m4(self) -> float:
        """Area moment of inertia about the thin (bending) axis, b h^3 / 12."""
        return self.width_m * self.thickness_m**3 / 12.0

    @property
    def bending_rigidity_Nm2(self) -> float:
        return self.youngs_modulus_Pa * self.second_moment_m4

    def free_length_m(self, tool_location_m: float) -> float:
        """Length of beam that bends under a load at the guide, m."""
        return tool_location_m - self.clamp_length_m

    def euler_bernoulli_stiffness_N_per_m(self, tool_location_m: float) -> float:
        """3 E I / L^3 at the guide, with L the free length."""
        return 3.0 * self.bending_rigidity_Nm2 / self.free_length_m(tool_location_m) ** 3


@dataclass
class ArmConfig:
    """The planar MICO's series-elastic joint servos and the limits of its interface.

    Joint stiffness: solved at build time so that, at the initial pose for
    ``calibration_location_m``, the tool-tip stiffness is the thesis's 5.17 N/mm along the
    tool normal and 6.30 N/mm across it (thesis 3.1.1).  Two figures fix two unknowns: the
    shoulder, which carries the largest moments, has its own stiffness, and the elbow and
    the wrist share one.  ``drake-clamp calibrate`` then measures the result by probe loads.

    Gravity: Kinova's controller compensates gravity; the station does the same with an
    inverse-dynamics gravity feed-forward computed on a model of the arm and tool.

    ``min_joint_move_rad``: appendix B, a commanded change smaller than about 0.005 rad
    produces no motion.  ``joint_velocity_limit_rad_per_s``: Kinova's published maximum
    joint speeds (36 deg/s for the large actuators, 48 deg/s for the small).
    ``joint_acceleration_limit_rad_per_s2``: position moves follow a trapezoidal velocity
    profile, as Kinova's trajectory generator does; 2 rad/s^2 is our choice (the thesis does
    not state it): a 0.04 rad move then takes 0.3 s instead of jumping at full speed, which
    would shake the beam with 30 N shear spikes.  The command
    period is that of the arm's 100 Hz API.  ``encoder_resolution_rad``: a 16-bit absolute
    encoder (2 pi / 65536); our assumption, the thesis does not state it.
    ``joint_damping_ratio``: of each servo about its own joint inertia at the initial pose.

    ``joint_sensor``: where the joint-angle sensor sits, for every chapter alike (what the
    controllers, the stiffness estimator and the interaction log read, and what a replay
    tracks).  ``"link"``: after the joint's compliance, on the link.  ``"motor"``: on the
    motor side after the gearbox, before the compliance, so it reads the servo's own motion.
    Kinova's Gen2 actuators (KA-75+ shoulder/elbow, KA-58 wrist) report the angle of an
    absolute position sensor on the actuator's output, after the harmonic drive: that is why
    the arm needs no homing at power-up.  The default is therefore ``"link"``, on the
    assumption that the lumped compliance of the station (the servo's position loop and the
    harmonic drive's flexspline) lies before that sensor; compliance in the links themselves
    would lie after it, and ``"motor"`` is the other bound.  Neither placement is chosen for
    the results it gives; ``compare-stiffness`` reports Table 4.2 for both.

    The actuator model, between the command and the servo's set-point:
    ``command_latency_s``, the transport delay of a command (a whole number of command
    periods; assumption: one cycle of the 100 Hz API, the command is applied at the next
    cycle after it arrives); ``velocity_time_constant_s``, per joint, the first-order lag
    with which the motor follows its reference motion (velocity-tracking dynamics).  Kinova
    publishes no velocity-loop bandwidth; 0.04 s (4 Hz) for the large KA-75+ actuators of
    the shoulder and elbow and 0.027 s (6 Hz) for the small KA-58 of the wrist are our
    assumption, of the order of a harmonic-drive servo carrying an arm's inertia.  Multi-joint
    position moves are synchronized: every joint of a move starts and stops together (each
    joint's speed and acceleration limits scaled down to the slowest joint's duration), the
    synchronous point-to-point move of industrial controllers.
    """

    tool_stiffness_normal_N_per_mm: float = 5.17
    tool_stiffness_shear_N_per_mm: float = 6.30
    calibration_location_m: float = 0.415
    joint_damping_ratio: float = 0.7
    min_joint_move_rad: float = 0.005
    joint_velocity_limit_rad_per_s: list[float] = field(
        default_factory=lambda: [0.628, 0.628, 0.838])
    joint_acceleration_limit_rad_per_s2: float = 2.0
    command_period_s: float = 0.01
    encoder_resolution_rad: float = 2.0 * math.pi / 65536.0
    joint_sensor: str = "link"
    command_latency_s: float = 0.01
    velocity_time_constant_s: list[float] = field(default_factory=lambda: [0.04, 0.04, 0.027])


JOINT_SENSORS = ("link", "motor")
STIFFNESS_VARIANTS = ("joint_by_joint", "synchronized")
START_POSES = ("kinematic", "map")


@dataclass
class SensorConfig:
    """The ATI Mini45 F/T sensor, reporting [F_z, F_x, T_y] in the tool-contact frame.

    Noise model (our choice, documented): white Gaussian noise per channel with standard
    deviation sigma = sqrt((a * |w| / 1.96)^2 + (r / sqrt(12))^2).  ``accuracy_95_fraction``
    is the thesis's accuracy (1.00%, 1.25%, 1.50% at 95% confidence, section 4.1.1), read as
    a fraction of the reading; ``resolution`` is the Mini45's published resolution
    (1/16 N, 1/16 N, 1/752 N m), which sets a floor so that the sensor is not noise-free at
    zero load.  The sensor is tared (its offset removed) at ``tare_time_s``, before any
    controller moves, as one does on the real robot.
    """

    accuracy_95_fraction: list[float] = field(default_factory=lambda: [0.0100, 0.0125, 0.0150])
    resolution: list[float] = field(default_factory=lambda: [1 / 16, 1 / 16, 1 / 752])
    sample_period_s: float = 0.01
    tare_time_s: float = 0.1
    seed: int = 0


@dataclass
class StationConfig:
    """The whole clamping station: arm, beam, sensor and the simulation's time step."""

    tool_location_m: float = 0.415
    time_step_s: float = 0.005
    arm: ArmConfig = field(default_factory=ArmConfig)
    beam: BeamConfig = field(default_factory=BeamConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)


@dataclass
class PushConfig:
    """The scripted push of the demo: the tool moves ``distance_m`` along its own axis
    (through the Jacobian at the initial pose), ramped over ``duration_s``, then holds."""

    distance_m: float = 0.014
    duration_s: float = 4.0
    hold_s: float = 2.0


@dataclass
class SafetyConfig:
    """The process limits every controller stops at (its safety stop), one set for all.

    If the measured F_z, |F_x| or |T_y| passes its limit in any command period once a run
    has started, the controller holds its command and the run ends as failed.  The thesis
    gives no such limits; these are ours: about 3 times the target normal force and 4 and
    6.7 times chapter 4's shear (7.5 N) and torque (0.15 N m) thresholds, well inside the
    Mini45's range, so that a correction can still recover from a transient but a run that
    shears or twists the beam without bound stops.  A target at or above ``normal_N`` is
    refused by validation.
    """

    normal_N: float = 30.0
    shear_N: float = 30.0
    torque_Nm: float = 1.0


@dataclass
class HeuristicConfig:
    """The heuristics-based controlled interaction (Algorithms 1/2, thesis 3.1.2 and 4.1.2).

    Defaults: target 10 N, dz = 2 mm, eps = 0.005 rad, mu = 1 mm (chapter 3) with chapter 4's
    thresholds |F_x| 7.5 N and |T_y| 0.15 N m, which the thesis derived from the robot's own
    minimum joint move (section 4.1.2).  Chapter 3's thresholds (2 N, 0.05 N m) are
    ``diagrams/heuristic_chapter3.yaml``: when one torque correction (eps) changes T_y by
    more than the width of the 0.1 N m band, Algorithm 2 limit-cycles there until
    ``max_steps`` ends the run as failed (the README gives the figures and the command).
    Each move travels at the joint speed limits and then waits ``settle_s`` before the sensor
    is read, long enough for a move's transient to die out (``learn_wrench.png`` shows it);
    1.2 s is chosen so that a step lasts about as long as the thesis's 1.4 s (280 s for
    about 200 steps).  The safety stop is ``SafetyConfig``'s;
    ``max_steps`` stops a run that does not converge.
    """

    target_normal_force_N: float = 10.0
    shear_threshold_N: float = 7.5
    torque_threshold_Nm: float = 0.15
    increment_m: float = 0.002
    correction_angle_rad: float = 0.005
    correction_distance_m: float = 0.001
    settle_s: float = 1.2
    start_s: float = 0.3
    max_steps: int = 600


@dataclass
class StiffnessConfig:
    """The stiffness-estimation based controlled interaction (Algorithm 3, thesis 4.1.3).

    ``probes_per_joint``: the initialization (Table 4.1's procedure) moves each joint by
    ``probe_move_rad`` forward and back this many times: the minimum move plus the largest
    spread a joint's deadband may have (``TrialVariationConfig``), so that a probe always
    moves its joint; the spread of
    the resulting dF/dtheta samples is each element's sigma^2.  ``min_measured_move_rad``:
    a record gives a joint's column a measurement only if that joint's sensed angle changed
    at least this much, so the filter never divides by a near-zero change (or by a command
    that the minimum-move deadband held).  It is 40% of the minimum move, not all of it: on
    a link-side sensor a commanded move shows smaller than itself, because the joints are
    compliant and coupled through the welded workpiece.  ``variance_floor``: the smallest sigma^2 per row (F_z, F_x, T_y), for
    probes that happen to agree.  ``max_condition``, ``max_joint_step_rad``: the guard on
    K^-1 (see ``stiffness_moves``).  ``final_margin_N``: the running force target is capped at
    the goal plus this margin, so the last increment stops near the goal instead of
    overshooting it by a whole increment (uncapped, 1.5 N increments pushed F_z past the
    safety limit), yet still asks enough to cross it.  Timing as ``HeuristicConfig``, safety
    stop ``SafetyConfig``'s.

    ``variant``: ``"joint_by_joint"`` is Algorithm 3 as written: each joint's share of an
    increment is applied and recorded in turn, so that each record measures one column of
    K_m (Eq. 4.8).  ``"synchronized"`` is ours: the whole K^-1 move of an increment is
    applied to all joints as one synchronized move, which avoids the shear of one joint's
    share moving alone; since such a move confounds the columns, K_m is then the probes'
    estimate, refined only by single-joint moves (the probes).  The default is
    ``"synchronized"`` because under the shared safety limits (``SafetyConfig``) the
    as-written variant trips the shear limit in its first increments on the thesis's beam
    (``drake-clamp compare-stiffness`` runs and reports both).
    """

    target_normal_force_N: float = 10.0
    normal_force_increment_N: float = 1.0
    final_margin_N: float = 0.5
    shear_threshold_N: float = 7.5
    torque_threshold_Nm: float = 0.15
    variant: str = "synchronized"
    probe_move_rad: float = 0.006
    probes_per_joint: int = 2
    min_measured_move_rad: float = 0.002
    variance_floor: list[float] = field(default_factory=lambda: [1.0, 1.0, 1e-4])
    max_condition: float = 1e6
    max_joint_step_rad: float = 0.05
    settle_s: float = 1.2
    start_s: float = 0.3
    max_steps: int = 200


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
    """

    speeds: list[float] = field(default_factory=lambda: [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128])
    final_force_tolerance: float = 0.10
    hold_s: float = 3.0
    start_s: float = 0.3
    sigmoid_steepness: float = 10.0
    loess_frac: float = 0.6666666666666666
    location_offset_m: float = 0.0025
    thesis_shear_limit_N: float = 4.0
    thesis_torque_limit_Nm: float = 0.1
    start_pose: str = "kinematic"
    connection_s: float = 1.0
    tracking_gain_per_s: float = 2.0


@dataclass
class PoseMapConfig:
    """The GP pose map and its active learning (thesis chapter 5, section 5.2).

    Candidate set S: ``first_location_m`` to ``last_location_m`` every ``location_step_m``
    (315-415 mm, 11 locations); each measured by the stiffness-based interaction in
    ``normal_force_increment_N`` steps (0.5 N) to the stiffness target; ``epsilon_rad``
    (0.01 rad) and ``max_measurements`` (M = 11) stop Algorithm 4.  Replays at the unmeasured
    ``replay_location_m`` (355 mm) use the map of ``replay_measurements`` (J = 4) locations;
    1x is a sigmoid of ``measurement_duration_s`` (93 s, section 5.2.2), acceptable while
    |F_x| < ``shear_limit_N`` (15 N) and |T_y| < ``torque_limit_Nm`` (0.3 N m) and F_z ends
    within ``replay.final_force_tolerance`` of the target.

    The true error of a map is scored on ``evaluation_locations_m``: fixed locations, none
    of them a candidate (by default the midpoints 320, 330, ..., 410 mm between them), each
    measured by its own stiffness-based interaction for the ground truth and never used for
    training, the same set for both strategies and every J.
    """

    first_location_m: float = 0.315
    last_location_m: float = 0.415
    location_step_m: float = 0.010
    normal_force_increment_N: float = 0.5
    epsilon_rad: float = 0.01
    max_measurements: int = 11
    replay_location_m: float = 0.355
    replay_measurements: int = 4
    measurement_duration_s: float = 93.0
    replay_speeds: list[float] = field(default_factory=lambda: [1, 2, 4, 8, 16, 32, 64, 128, 256, 512])
    shear_limit_N: float = 15.0
    torque_limit_Nm: float = 0.3
    evaluation_locations_m: list[float] = field(
        default_factory=lambda: [round(0.320 + 0.010 * k, 6) for k in range(10)])

    def candidate_locations_m(self) -> list[float]:
        """The candidate set S: first to last location every step (m, rounded to 1 um)."""
        n = int(round((self.last_location_m - self.first_location_m) / self.location_step_m)) + 1
        return [round(self.first_location_m + k * self.location_step_m, 6) for k in range(n)]


@dataclass
class DemoConfig:
    """What ``drake-clamp demo`` runs of the campaigns: ``compare_trials`` seeded trials per
    cell of the chapter-4 comparison (``--full`` runs the thesis's 7), at the
    ``compare_cells`` increments per method nearest 1 N (of Table 4.2's six), on ``jobs``
    processes."""

    compare_trials: int = 2
    compare_cells: int = 6
    jobs: int = 2


@dataclass
class TrialVariationConfig:
    """What makes one trial differ from the next, each from a named physical source, drawn
    from the trial's seed (``drake_clamp.station.variation``).  A real cell never repeats
    exactly; identical simulated trials would claim a robustness that was never tested.

    * ``contact_location_tolerance_m``: the guide is re-clamped on the beam between trials,
      and the tool seated on it, within +/- this (uniform) of the nominal X_w.  0.5 mm is
      our assumption: a guide set by hand against a scale with millimetre marks.
    * ``min_joint_move_spread_rad``: the minimum-move deadband of each joint (appendix B:
      "approximately +/- 0.005 rad") is drawn uniform within +/- this of
      ``station.arm.min_joint_move_rad``: backlash and stiction differ from joint to joint
      and from day to day.  1 mrad (20%) is our assumption, the resolution to which
      appendix B's figures give the deadband.
    * ``ft_drift_std_per_s``: after the tare, the F/T offset drifts at a constant rate per
      channel [F_z N/s, F_x N/s, T_y N m/s], drawn Gaussian with this standard deviation.
      Our assumption: 2 mN/s and 20 uN m/s, a strain-gauge sensor's thermal drift for a few
      tenths of a kelvin of warming over a two-minute run (0.2 N, 2 mN m over 100 s).

    ``enabled: false`` (or the CLI's ``--no-variation``) gives trials that differ
    only by the sensor noise, for debugging.  Replays run on the nominal station.
    """

    enabled: bool = True
    contact_location_tolerance_m: float = 0.0005
    min_joint_move_spread_rad: float = 0.001
    ft_drift_std_per_s: list[float] = field(default_factory=lambda: [0.002, 0.002, 2e-5])


@dataclass
class Scenario:
    station: StationConfig = field(default_factory=StationConfig)
    push: PushConfig = field(default_factory=PushConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    heuristic: HeuristicConfig = field(default_factory=HeuristicConfig)
    stiffness: StiffnessConfig = field(default_factory=StiffnessConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    pose_map: PoseMapConfig = field(default_factory=PoseMapConfig)
    demo: DemoConfig = field(default_factory=DemoConfig)
    variation: TrialVariationConfig = field(default_factory=TrialVariationConfig)


def load_scenario(path: str | Path | None) -> Scenario:
    """Loads and validates a scenario file; ``None`` gives the thesis defaults."""
    if path is None:
        scenario = Scenario()
    else:
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(str(path), "scenario file not found")
        try:
            scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=Scenario())
        except Exception as error:  # Drake's YAML errors are RuntimeError/TypeError/yaml.
            reason = " ".join(str(error).split())
            raise ScenarioError(str(path), f"cannot be read: {reason}") from None
    validate(scenario)
    return scenario


def _walk(obj, prefix=""):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            yield from _walk(value, name + ".")
        else:
            yield name, value


_NON_NEGATIVE = {"station.arm.min_joint_move_rad", "station.arm.encoder_resolution_rad",
                 "station.arm.command_latency_s", "station.arm.velocity_time_constant_s",
                 "replay.connection_s", "replay.tracking_gain_per_s",
                 "variation.contact_location_tolerance_m", "variation.min_joint_move_spread_rad",
                 "variation.ft_drift_std_per_s",
                 "station.sensor.tare_time_s", "station.sensor.seed",
                 "station.sensor.accuracy_95_fraction", "station.sensor.resolution",
                 "push.hold_s", "push.distance_m", "heuristic.start_s", "replay.start_s",
                 "stiffness.start_s",
                 "replay.location_offset_m",
                 "station.beam.clamp_length_m", "station.beam.guide_thickness_m",
                 "station.beam.guide_mass_kg", "station.beam.damping_time_constant_s"}
# Fields that may be of either sign.
_SIGNED = {"station.beam.mount_x_m", "station.beam.mount_z_m"}


def validate(scenario: Scenario) -> None:
    """Raises ScenarioError naming the first bad field: NaN, infinite, wrong sign, or a
    geometry that cannot be built."""
    for name, value in _walk(scenario):
        if isinstance(value, (str, bool)):
            continue  # the text fields are checked against their choices below
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ScenarioError(name, f"must be a number (got {v!r})")
            if not math.isfinite(v):
                raise ScenarioError(name, f"must be finite (got {v})")
            if name in _SIGNED:
                continue
            if name in _NON_NEGATIVE:
                if v < 0:
                    raise ScenarioError(name, f"must be >= 0 (got {v})")
            elif v <= 0:
                raise ScenarioError(name, f"must be > 0 (got {v})")
    if scenario.heuristic.max_steps != int(scenario.heuristic.max_steps):
        raise ScenarioError("heuristic.max_steps", "must be an integer")
    if not 1 <= scenario.demo.compare_cells <= 6:
        raise ScenarioError("demo.compare_cells", f"must be 1 to 6 (got {scenario.demo.compare_cells})")
    if scenario.demo.compare_trials < 2:
        raise ScenarioError("demo.compare_trials", "must be at least 2 (a standard deviation)")
    for name, value, allowed in (
            ("station.arm.joint_sensor", scenario.station.arm.joint_sensor, JOINT_SENSORS),
            ("stiffness.variant", scenario.stiffness.variant, STIFFNESS_VARIANTS),
            ("replay.start_pose", scenario.replay.start_pose, START_POSES)):
        if value not in allowed:
            raise ScenarioError(name, f"must be one of {', '.join(map(repr, allowed))} (got {value!r})")
    safety = scenario.safety
    for name, target in (("heuristic.target_normal_force_N", scenario.heuristic.target_normal_force_N),
                         ("stiffness.target_normal_force_N", scenario.stiffness.target_normal_force_N)):
        if target >= safety.normal_N:
            raise ScenarioError(name, f"{target} N is not below the safety limit "
                                      f"safety.normal_N = {safety.normal_N} N")
    for name, threshold, limit in (
            ("heuristic.shear_threshold_N", scenario.heuristic.shear_threshold_N, safety.shear_N),
            ("stiffness.shear_threshold_N", scenario.stiffness.shear_threshold_N, safety.shear_N),
            ("heuristic.torque_threshold_Nm", scenario.heuristic.torque_threshold_Nm, safety.torque_Nm),
            ("stiffness.torque_threshold_Nm", scenario.stiffness.torque_threshold_Nm, safety.torque_Nm)):
        if threshold >= limit:
            raise ScenarioError(name, f"{threshold} is not below its safety limit {limit}")
    variation = scenario.variation
    if variation.min_joint_move_spread_rad > scenario.station.arm.min_joint_move_rad:
        raise ScenarioError("variation.min_joint_move_spread_rad",
                            f"must not exceed station.arm.min_joint_move_rad = "
                            f"{scenario.station.arm.min_joint_move_rad} (got "
                            f"{variation.min_joint_move_spread_rad})")
    largest_deadband = scenario.station.arm.min_joint_move_rad + \
        (variation.min_joint_move_spread_rad if variation.enabled else 0.0)
    if scenario.stiffness.probe_move_rad < largest_deadband - 1e-12:
        raise ScenarioError("stiffness.probe_move_rad",
                            f"{scenario.stiffness.probe_move_rad} rad is below the largest minimum "
                            f"joint move ({largest_deadband:.4g} rad, with the trial variation): "
                            "a probe would not move its joint")
    if len(variation.ft_drift_std_per_s) != 3:
        raise ScenarioError("variation.ft_drift_std_per_s", "must list 3 values: F_z, F_x, T_y")
    arm = scenario.station.arm
    if len(arm.velocity_time_constant_s) != 3:
        raise ScenarioError("station.arm.velocity_time_constant_s", "must list 3 values, one per joint")
    steps = arm.command_latency_s / arm.command_period_s
    if abs(steps - round(steps)) > 1e-6:
        raise ScenarioError("station.arm.command_latency_s",
                            f"must be a whole number of command periods ({arm.command_period_s} s; "
                            f"got {arm.command_latency_s})")
    if not scenario.replay.speeds:
        raise ScenarioError("replay.speeds", "must list at least one speed factor")
    station = scenario.station
    beam = station.beam
    if beam.num_links < 2 or int(beam.num_links) != beam.num_links:
        raise ScenarioError("station.beam.num_links", f"must be an integer >= 2 (got {beam.num_links})")
    for name in ("arm.joint_velocity_limit_rad_per_s",):
        if len(station.arm.joint_velocity_limit_rad_per_s) != 3:
            raise ScenarioError(f"station.{name}", "must list 3 values, one per joint")
    for name in ("accuracy_95_fraction", "resolution"):
        if len(getattr(station.sensor, name)) != 3:
            raise ScenarioError(f"station.sensor.{name}", "must list 3 values: F_z, F_x, T_y")
    for name, x_w in (("station.tool_location_m", station.tool_location_m),
                      ("station.arm.calibration_location_m", station.arm.calibration_location_m)):
        lowest = beam.clamp_length_m + 0.01
        highest = beam.length_m - 0.01
        if not lowest <= x_w <= highest:
            raise ScenarioError(name, f"{x_w} m is outside the beam's free length "
                                      f"[{lowest:.3f}, {highest:.3f}] m")
    for name, period in (("station.arm.command_period_s", station.arm.command_period_s),
                         ("station.sensor.sample_period_s", station.sensor.sample_period_s)):
        if period > 0.1:
            raise ScenarioError(name, f"must be <= 0.1 s (got {period})")
        if period < station.time_step_s - 1e-12:
            raise ScenarioError(name, f"must be >= time_step_s = {station.time_step_s} s (got {period})")
    pose_map = scenario.pose_map
    if not pose_map.evaluation_locations_m:
        raise ScenarioError("pose_map.evaluation_locations_m",
                            "must list at least one location (the true error is scored there)")
    candidates = pose_map.candidate_locations_m()
    shared = [x for x in pose_map.evaluation_locations_m
              if any(abs(x - c) < 1e-6 for c in candidates)]
    if shared:
        raise ScenarioError("pose_map.evaluation_locations_m",
                            f"{', '.join(f'{x:g}' for x in shared)} m {'is' if len(shared) == 1 else 'are'} "
                            "among the candidates; "
                            "the evaluation set must be disjoint from the candidates "
                            f"({pose_map.first_location_m:g}-{pose_map.last_location_m:g} m "
                            f"every {pose_map.location_step_m:g} m)")

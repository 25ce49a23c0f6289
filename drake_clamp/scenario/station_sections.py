"""The station's sections of a scenario: the beam, the arm, the F/T sensor and the station
that holds them (``Scenario.station``), with the thesis's setup as defaults (sections 3.1.1,
4.1.1 and appendix B).

World frame of the station: x horizontal, from the robot towards the beam; z up; the arm's
joints and the beam's bending joints turn about y.  The beam stands on its mount at
x = ``beam.mount_x_m``, z = ``beam.mount_z_m`` and rises along +z.

The figures computed from these fields (Euler-Bernoulli's stiffness, the free length, the
encoders' resolution) are mechanics, in ``drake_clamp.physics.beams``; the properties
here call it.
"""


# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass, field

from drake_clamp.physics import beams
from drake_clamp.scenario.fields import (PER_CHANNEL, PER_JOINT, ScenarioError, choice,
                                         integer, non_negative, positive, signed)
from drake_clamp.scenario.world_sections import WorldConfig

JOINT_SENSORS = ("link", "motor")


def after_tare(scenario, name: str, start_s: float) -> None:
    """A start time must come after the sensor's tare: a command sent before it would
    load the sensor while it tares, and that force would be tared away."""
    tare = scenario.station.sensor.tare_time_s
    if not start_s > tare:
        raise ScenarioError(name, f"{start_s} s is not after the sensor's tare at "
                                  f"station.sensor.tare_time_s = {tare} s: a command sent "
                                  "before the tare loads the sensor while it tares, and that "
                                  "force is tared away")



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

    ``poissons_ratio``: 0.33 for 6061-T6; only the spatial beam (``station.beam3d``) reads
    it, for the shear modulus of its torsion, G = E / (2 (1 + nu)).
    """

    youngs_modulus_Pa: float = positive(68.9e9)
    density_kg_per_m3: float = positive(2700.0)
    width_m: float = positive(0.0189)
    thickness_m: float = positive(0.00315)
    length_m: float = positive(0.600)
    clamp_length_m: float = non_negative(0.031)
    num_links: int = integer(10, minimum=2)
    mount_x_m: float = signed(0.227)
    mount_z_m: float = signed(0.160)
    mount_axial_stiffness_N_per_m: float = positive(10120.0)
    damping_time_constant_s: float = non_negative(1e-3)
    guide_thickness_m: float = non_negative(0.005)
    guide_mass_kg: float = non_negative(0.010)
    poissons_ratio: float = non_negative(0.33)

    @property
    def second_moment_m4(self) -> float:
        """Area moment of inertia about the thin (bending) axis, b h^3 / 12."""
        return beams.second_moment_m4(self.width_m, self.thickness_m)

    @property
    def bending_rigidity_Nm2(self) -> float:
        return beams.bending_rigidity_Nm2(self.youngs_modulus_Pa, self.second_moment_m4)

    @property
    def wide_bending_rigidity_Nm2(self) -> float:
        """E I about the wide axis (deflection across the beam, world y), E h b^3 / 12."""
        return beams.bending_rigidity_Nm2(
            self.youngs_modulus_Pa, beams.second_moment_m4(self.thickness_m, self.width_m))

    @property
    def torsional_rigidity_Nm2(self) -> float:
        """Saint-Venant's G J of the rectangular section, J = beta(b/t) b t^3."""
        return (beams.shear_modulus_Pa(self.youngs_modulus_Pa, self.poissons_ratio)
                * beams.rectangular_torsion_constant_m4(self.width_m, self.thickness_m))

    def free_length_m(self, tool_location_m: float) -> float:
        """Length of beam that bends under a load at the guide, m."""
        return beams.free_length_m(tool_location_m, self.clamp_length_m)

    def euler_bernoulli_stiffness_N_per_m(self, tool_location_m: float) -> float:
        """3 E I / L^3 at the guide, with L the free length."""
        return beams.cantilever_stiffness_N_per_m(self.bending_rigidity_Nm2,
                                                      self.free_length_m(tool_location_m))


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
    period is that of the arm's 100 Hz API.  ``encoder_counts_per_turn``: Kinova's published
    resolution of the joint position sensors, 3,686,400 counts per turn on the KA-75+
    actuators (shoulder, elbow) and 2,534,400 on the KA-58 (wrist) (kinova-ros issue 243);
    0 reads the angle exactly.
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

    The arm interface as Kinova documents it (kinova-ros README and issues; see
    ``drake-clamp fidelity`` for what each does to the figures):

    * ``command_streaming_rate_hz``: the rate at which commands reach the arm.  The arm's
      DSP executes one command per 10 ms cycle (``command_period_s``) from a first-in,
      first-out buffer of ``command_buffer_size`` entries (2000, kinova-ros README).  At
      exactly 100 Hz, Kinova's requirement and what the station's controllers do, one command
      arrives each cycle.  Slower, some cycles find the buffer empty and the joint does not
      move that cycle (velocity commands: "the robot will not be able to achieve the
      requested velocity"; position commands: the set-point holds).  Faster, the buffer
      fills and the arm keeps moving after the commands stop; a full buffer drops new
      commands.  The README documents the buffer for velocity commands; position commands
      are goals, so faster streaming only replaces the goal.  A streaming rate other than
      100 Hz is a user's error, not a property of the arm: the default is 100 Hz and the
      study shows what 90 and 110 Hz do.
    * ``velocity_deadband_rad_per_s``: a joint velocity command smaller than this produces
      no motion.  Kinova's users report a deadband for Cartesian velocity commands (below
      about 0.03 m/s or 0.2 rad/s, kinova-ros issue 205); no joint-level figure is
      published, so the value is an assumption, off (0) by default.
    * ``joint_coulomb_friction_Nm``, ``joint_breakaway_friction_ratio``,
      ``joint_stribeck_velocity_rad_per_s``, ``joint_viscous_friction_Nm_s_per_rad``:
      friction in the harmonic drives, which the position servo leaves uncompensated
      (kinova-ros issue 423 reports its effect, not its size).  The joint sticks while the
      servo's torque minus the load stays below the breakaway torque (ratio x Coulomb); in
      motion the friction falls to the Coulomb level over the Stribeck velocity (stick-slip),
      plus the viscous term.  Kinova publishes no friction figures: all sizes are
      assumptions, off (0) by default.

    ``tool_contact_compliance_rad_per_Nm``: a rotational compliance about the tool's y axis
    between the F/T sensor's tool side and the contact (the 3D-printed tool and guide: the
    guide's clearance and plastic insert, a bolted plastic tool), lumped as a torsion spring
    of stiffness 1 / compliance about a pivot on the tool's axis ``tool_contact_pivot_m``
    behind the contact: 0 (the default) at the contact, the tool/guide interface; 0.060 m
    at the tool's root on the sensor face (``station.station``: the tool on a revolute
    joint there, a PD spring under SAP).  The thesis gives no figure; a compliance of 0
    (the default) is rigid, the tool welded to the sensor.  The physics reads it; the
    nominal model (the kinematics a controller uses, the joint stiffnesses solved from the
    thesis's tool stiffness, Kinova's gravity compensation) stays rigid, as Kinova's
    kinematics is: the compliance comes on top of the joints' in series.  A force through
    the pivot does not turn it, so the thesis's tool stiffness probes (forces at the
    contact, ``drake-clamp calibrate``) see it only through the lever
    ``tool_contact_pivot_m``: with the pivot at the contact, not at all.
    """

    tool_stiffness_normal_N_per_mm: float = positive(5.17)
    tool_stiffness_shear_N_per_mm: float = positive(6.30)
    calibration_location_m: float = positive(0.415)
    joint_damping_ratio: float = positive(0.7)
    min_joint_move_rad: float = non_negative(0.005)
    joint_velocity_limit_rad_per_s: list[float] = positive(
        factory=lambda: [0.628, 0.628, 0.838], length3=PER_JOINT)
    joint_acceleration_limit_rad_per_s2: float = positive(2.0)
    command_period_s: float = positive(0.01)
    encoder_counts_per_turn: list[float] = non_negative(
        factory=lambda: [3686400.0, 3686400.0, 2534400.0], length3=PER_JOINT)
    joint_sensor: str = choice(JOINT_SENSORS, "link")
    command_latency_s: float = non_negative(0.01)
    velocity_time_constant_s: list[float] = non_negative(
        factory=lambda: [0.04, 0.04, 0.027], length3=PER_JOINT)
    command_streaming_rate_hz: float = positive(100.0)
    command_buffer_size: int = integer(2000, minimum=1)
    velocity_deadband_rad_per_s: float = non_negative(0.0)
    joint_coulomb_friction_Nm: list[float] = non_negative(
        factory=lambda: [0.0, 0.0, 0.0], length3=PER_JOINT)
    joint_breakaway_friction_ratio: float = positive(1.5)
    joint_stribeck_velocity_rad_per_s: float = positive(0.01)
    joint_viscous_friction_Nm_s_per_rad: list[float] = non_negative(
        factory=lambda: [0.0, 0.0, 0.0], length3=PER_JOINT)
    tool_contact_compliance_rad_per_Nm: float = non_negative(0.0)
    tool_contact_pivot_m: float = non_negative(0.0)

    def encoder_resolution_rad(self) -> list[float]:
        """Per joint, 2 pi / counts per turn (rad; 0 where the angle is read exactly)."""
        return beams.encoder_resolution_rad(self.encoder_counts_per_turn)

    def check(self, scenario, prefix: str) -> None:
        if self.joint_breakaway_friction_ratio < 1.0:
            raise ScenarioError(f"{prefix}joint_breakaway_friction_ratio",
                                f"must be >= 1: the breakaway torque is at least the Coulomb "
                                f"friction (got {self.joint_breakaway_friction_ratio})")
        steps = self.command_latency_s / self.command_period_s
        if abs(steps - round(steps)) > 1e-6:
            raise ScenarioError(f"{prefix}command_latency_s",
                                f"must be a whole number of command periods ({self.command_period_s} s; "
                                f"got {self.command_latency_s})")


@dataclass
class SensorConfig:
    """The ATI Mini45 F/T sensor, reporting [F_z, F_x, T_y] in the tool-contact frame.

    The sensor as ATI specifies it:

    * ``accuracy_95_fraction``: the accuracy the thesis quotes (1.00%, 1.25%, 1.50% at 95%
      confidence, section 4.1.1), which ATI states as a fraction of ``full_scale`` and which
      is largely systematic: a calibration error of the individual sensor, constant over a
      campaign.  The station draws one 3x3 error matrix E per ``calibration_seed`` (the
      sensor's serial number, held across every trial of a campaign) and reports
      (I + E) w; E_ij is Gaussian with standard deviation a_i FS_i / (1.96 FS_j sqrt(3)),
      so that under a full-scale load on all three channels the error of channel i is
      within a_i FS_i at 95% (``calibration_error_matrix``).
    * ``full_scale``: the Mini45's SI-145-5 calibration, 290 N (F_z), 145 N (F_x), 5 N m
      (T_y), the calibration whose resolution is ``resolution``; the six-axis sensor of
      the spatial station takes F_x's for F_x and F_y, T_y's for T_x, T_y and T_z
      (``spatial_station.per_channel``), which is ATI's SI-145-5 by axis: F_x, F_y 145 N,
      F_z 290 N, T_x, T_y, T_z 5 N m.  The one source of the sensor's range: the
      calibration error is sized by it and the reading saturates at it (a raw reading,
      before the tare, clipped to +-full scale; ``StationSensors``), which stops any run
      with one line naming the channel (``systems.safety.SafetyStop``).
    * ``resolution``: ATI's resolution for that calibration (1/16 N, 1/16 N, 1/752 N m);
      the sensor's white noise has this standard deviation on every channel.
    * The sensor is tared (its offset removed) at ``tare_time_s``, before any controller
      moves, as one does on the real robot: on its own noisy reading, so the tare's noise
      stays in every later reading.
    """

    accuracy_95_fraction: list[float] = non_negative(
        factory=lambda: [0.0100, 0.0125, 0.0150], length3=PER_CHANNEL)
    full_scale: list[float] = positive(
        factory=lambda: [290.0, 145.0, 5.0], length3=PER_CHANNEL)
    resolution: list[float] = non_negative(
        factory=lambda: [1 / 16, 1 / 16, 1 / 752], length3=PER_CHANNEL)
    calibration_seed: int = integer(0, minimum=0)
    sample_period_s: float = positive(0.01)
    tare_time_s: float = non_negative(0.1)
    seed: int = integer(0, minimum=0)


@dataclass
class PanelConfig:
    """A cantilevered 6061-T6 plate (the issue-22 panel, not in the thesis): clamped along
    its edge x = 0, ``length_m`` along x, ``width_m`` across (y from -width/2 to
    +width/2), normal z; the spatial station's workpiece, whose work locations are points
    (x, y) on it.  The sheet is the beam's stock (3.15 mm).

    It is modelled as ``num_cells_x`` by ``num_cells_y`` rigid plates on a grid, joined by
    bushings whose stiffnesses follow from Kirchhoff's plate energy
    (``drake_clamp.physics.plates.lattice_springs`` derives them); Poisson's
    coupling needs nu <= 1/3 and cells no more elongated than 1/sqrt(nu) (1.74 at 0.33).
    ``damping_time_constant_s``: stiffness-proportional damping, d = tau k, on every
    bushing."""

    youngs_modulus_Pa: float = positive(68.9e9)
    poissons_ratio: float = non_negative(0.33)
    density_kg_per_m3: float = positive(2700.0)
    length_m: float = positive(0.400)
    width_m: float = positive(0.300)
    thickness_m: float = positive(0.00315)
    num_cells_x: int = integer(8, minimum=2)
    num_cells_y: int = integer(6, minimum=2)
    damping_time_constant_s: float = non_negative(1e-3)


STATION_KINDS = ("planar", "spatial")
SPATIAL_WORKPIECES = ("panel", "beam")
SPATIAL_SEATS = ("weld", "foot")


def check_on_panel(name: str, panel, x: float, y: float) -> None:
    """ScenarioError naming the field ``name`` unless (x, y) m (x along the panel from its
    clamp, y across it) is on ``panel`` (a ``PanelConfig``)."""
    if not (0.0 < x <= panel.length_m and abs(y) <= panel.width_m / 2):
        raise ScenarioError(name, f"({x}, {y}) m is not on the "
                                  f"{panel.length_m} x {panel.width_m} m panel")


@dataclass
class SpatialConfig:
    """The spatial station (``station.kind: spatial``, issue 22; docs/spatial.md, "The
    spatial station"): the six-joint MICO seated on a workpiece.

    * ``workpiece``: ``panel`` (``panel``, the cantilevered plate) or ``beam`` (the thesis's
      beam in 3-D, ``station.beam``, the guide at ``station.tool_location_m``).
    * ``location_x_m``, ``location_y_m``: the panel's work location (x along the panel from
      its clamp, y across it; m, in the panel's frame), where the tool is seated.
    * ``calibration_x_m``, ``calibration_y_m``: the panel locations (pairwise) at which
      ``calibrate`` measures the workpiece's point stiffness.
    * ``panel_mass_fraction``: the share of the panel's mass that moves with the work point
      in the station's condensed panel (a cantilever's tip carries about a quarter).
    * ``time_step_s``: the spatial plant's time step (s; the planar station keeps
      ``station.time_step_s``).  1 ms, because the tool's weld to the workpiece is a SAP
      constraint whose near-rigid regularization makes it a spring of stiffness ~1/dt^2: at
      5 ms it is ~110 N/mm on the panel, soft beside the arm, and the seated F_x is 31% low;
      at 1 ms the seated forces are within 1% of 0.25 ms.  On the beam 1 ms is not converged
      (docs/spatial.md, "The time step" and "Push"), so the station refuses to seat the
      tool on the beam (``spatial_station.BEAM_REFUSED``; the calibration's probes of the
      beam's statics, with the tool free, still run).
    * ``seat``: how the tool holds the workpiece.  ``weld`` (the default): bolted, a SAP weld
      constraint (thesis 3.1.1).  ``foot``: a pressure foot, a one-sided contact that can
      lift off, with Coulomb friction for the shear (``station.spatial_station``): a ring
      of ``foot_points`` point contacts of radius ``foot_radius_m`` about the tool's axis,
      ``foot_stiffness_N_per_m`` in all (SAP's near-rigid regularization at the step caps
      it, as it does the weld's), friction ``foot_friction``: 0.47, aluminium on mild
      steel, dry, sliding (0.61 static; The Engineering ToolBox, "Friction and Friction
      Coefficients"; SAP uses one coefficient, and the lower is the cautious one)."""

    workpiece: str = choice(SPATIAL_WORKPIECES, "panel")
    location_x_m: float = positive(0.375)
    location_y_m: float = signed(0.0)
    calibration_x_m: list[float] = positive(factory=lambda: [0.375, 0.225, 0.175])
    calibration_y_m: list[float] = signed(factory=lambda: [0.0, 0.025, -0.075])
    panel: PanelConfig = field(default_factory=PanelConfig)
    panel_mass_fraction: float = positive(0.25)
    time_step_s: float = positive(0.001)
    seat: str = choice(SPATIAL_SEATS, "weld")
    foot_radius_m: float = positive(0.004)
    foot_points: int = integer(4, minimum=3)
    foot_stiffness_N_per_m: float = positive(1e7)
    foot_friction: float = positive(0.47)

    def check(self, scenario, prefix: str) -> None:
        if len(self.calibration_x_m) != len(self.calibration_y_m):
            raise ScenarioError(prefix + "calibration_y_m",
                                f"must list as many values as calibration_x_m "
                                f"({len(self.calibration_x_m)})")
        for name, x, y in [("location_x_m", self.location_x_m, self.location_y_m)] + [
                ("calibration_x_m", x, y) for x, y in zip(self.calibration_x_m, self.calibration_y_m)]:
            check_on_panel(prefix + name, self.panel, x, y)


@dataclass
class StationConfig:
    """The whole clamping station: arm, beam, sensor and the simulation's time step.

    ``kind``: ``planar`` (the thesis's three-joint station, the default) or ``spatial``
    (the six-joint MICO on a panel or the 3-D beam, ``spatial``)."""

    tool_location_m: float = positive(0.415)
    time_step_s: float = positive(0.005)
    arm: ArmConfig = field(default_factory=ArmConfig)
    beam: BeamConfig = field(default_factory=BeamConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    kind: str = choice(STATION_KINDS, "planar")
    spatial: SpatialConfig = field(default_factory=SpatialConfig)
    world: WorldConfig = field(default_factory=WorldConfig)

    def check(self, scenario, prefix: str) -> None:
        beam = self.beam
        world = self.world
        for name, nominal in (("beam_thickness_tolerance_m", beam.thickness_m),
                              ("beam_width_tolerance_m", beam.width_m),
                              ("clamp_length_tolerance_m", beam.clamp_length_m + 0.01),
                              ("youngs_modulus_tolerance_fraction", 1.0),
                              ("mount_stiffness_tolerance_fraction", 1.0),
                              ("servo_stiffness_tolerance_fraction", 1.0),
                              ("link_length_tolerance_m", 0.160),  # the shortest link
                              ("tool_mass_tolerance_fraction", 1.0)):
            if getattr(world, name) >= 0.5 * nominal:
                raise ScenarioError(f"{prefix}world.{name}", f"must be under half the nominal "
                                    f"value, {0.5 * nominal:g} (got {getattr(world, name)})")
        for name in ("joint_zero_offset_tolerance_rad", "sensor_mounting_tolerance_rad"):
            if getattr(world, name) >= 0.05:  # 3 deg: a misassembled arm, not a tolerance
                raise ScenarioError(f"{prefix}world.{name}", "must be under 0.05 rad (3 deg: "
                                    f"beyond, the arm is misassembled; got {getattr(world, name)})")
        if world.panel_thickness_tolerance_m >= 0.5 * self.spatial.panel.thickness_m:
            raise ScenarioError(f"{prefix}world.panel_thickness_tolerance_m", "must be under "
                                f"half the panel's thickness, {0.5 * self.spatial.panel.thickness_m:g}"
                                f" (got {world.panel_thickness_tolerance_m})")
        for name, x_w in (("tool_location_m", self.tool_location_m),
                          ("arm.calibration_location_m", self.arm.calibration_location_m)):
            lowest = beam.clamp_length_m + 0.01
            highest = beam.length_m - 0.01
            if not lowest <= x_w <= highest:
                raise ScenarioError(prefix + name, f"{x_w} m is outside the beam's free length "
                                                   f"[{lowest:.3f}, {highest:.3f}] m")
        for name, period in (("arm.command_period_s", self.arm.command_period_s),
                             ("sensor.sample_period_s", self.sensor.sample_period_s)):
            if period > 0.1:
                raise ScenarioError(prefix + name, f"must be <= 0.1 s (got {period})")
            if period < self.time_step_s - 1e-12:
                raise ScenarioError(prefix + name,
                                    f"must be >= time_step_s = {self.time_step_s} s (got {period})")


"""The clamping station: one factory that builds the simulated hardware as a Drake Diagram.

The planar sibling of the station family (``station.base`` holds what it shares with the
spatial station, ``station.kinds`` the table of the kinds): the three-joint arm
(``arm.py``) seated on the beam's guide (``beam.py``).

``MakeClampStation(config)`` returns a ``ClampStation`` whose ``diagram`` has these ports:

input
  ``joint_position_command``   3 joint angles (rad), the arm's position interface, or, for a
                               station built with ``interface="velocity"``,
  ``joint_velocity_command``   3 joint velocities (rad/s), the arm's velocity interface
output
  ``joint_position_measured``  joint sensor readings (rad), every command period, on the
                               link or the motor side (``ArmConfig.joint_sensor``)
  ``wrench_measured``          [F_z, F_x, T_y] in the tool-contact frame (N, N, N m), noisy
  ``wrench_true``              the same without noise, for evaluation only
  ``wrench_saturated``         1 on each channel whose raw reading is at the Mini45's
                               calibrated range (``SensorConfig.full_scale``), else 0
  ``tool_pose``                [x, z, pitch] of the tool tip in the world (m, m, rad)
  ``beam_deflection``          [normal, axial, rotation] of the guide from rest (m, m, rad)
  ``joint_setpoint``           what the servo is holding after the minimum-move deadband
  ``plant_state``              the MultibodyPlant's full state (for visualization, logs)
  ``reaction_forces``          the plant's joint reaction forces; the F/T sensor's weld
                               among them (``sim-driver`` publishes its reading from it)
  ``external_force``           (input) spatial forces on bodies, for calibration probes

Inside: command -> ``ArmInterface`` (transport delay ``command_latency_s``, the arm's
command buffer at the streaming rate, minimum-move deadband and trajectory generator, or
velocity deadband and integration; the motor's velocity-tracking lag) -> PD
(series-elastic) joints of the arm in a discrete MultibodyPlant (SAP), with an
inverse-dynamics gravity feed-forward on a model of the arm and tool (Kinova's gravity
compensation) and, where configured, the harmonic drives' friction; the tool welded to the
beam's guide by a SAP weld constraint (and, where ``ArmConfig.tool_contact_compliance_rad_per_Nm``
is set, turning against the sensor about a pivot on its axis on a torsion spring:
``_add_compliant_tool``); ``StationSensors`` (encoders at Kinova's published
resolution, the F/T sensor with its calibration error, seeded white noise and a tare on
its own noisy reading); ``StationObserver`` (the kinematic read-outs, evaluated only on
demand).
``MakeBarePlant`` builds the same physics without the devices, for the speed benchmark.

The world and the model: ``config`` is the *nominal* station, what the lab knows.  The
physics (the beam, its mount and clamp, where the guide sits, the servos' stiffnesses) is
built from the true station that ``config.world`` draws about it
(``scenario.world.draw_world``); everything the station hands to a controller
(``ClampStation.config``, ``kinematics``, ``joint_stiffness_Nm_per_rad``,
``nominal_joint_stiffness``) and Kinova's gravity compensation are the nominal model's.
With ``world.tolerances: none`` the two are one, as before.

Why a weld constraint and not a stiff bushing: the constraint is solved implicitly inside
SAP and stays stable at the default step, where an explicit stiff bushing between a 40 g
tool and a light beam link diverges.  The tool and guide are in fact bolted-firm (thesis
3.1.1: "a firm connection is made between the robot and the flexible beam").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, ModelInstanceIndex, PdControllerGains,
                                    RevoluteJoint)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain, Saturation

from drake_clamp.scenario import ScenarioError, StationConfig
from drake_clamp.scenario.world import draw_world
from drake_clamp.station.arm import (ARM_JOINTS, SENSOR_JOINT, TOOL_COMPLIANCE_JOINT,
                                     TOOL_FRAME, ArmKinematics, add_arm,
                                     joint_stiffness_for_tool_stiffness, planar_arm_text,
                                     split_tool, tool_pose_from_transform)
from drake_clamp.station.beam import Beam, add_beam, guide_rest_pose, tool_frame_stiffness
from drake_clamp.station.base import (BarePlant, DeviceFigures, StationBase,
                                      StationPhysics, add_devices, add_plant, add_visualizer,
                                      export_ports, make_bare_plant, offset_input,
                                      with_offset)
from drake_clamp.station.devices import StationObserver, WrenchArrow, sensor_mounting_map
from drake_clamp.station.variation import TrialDraw, nominal_draw


def initial_joint_angles(kinematics: ArmKinematics, config: StationConfig,
                         tool_location_m: float, field_name: str) -> np.ndarray:
    """The station's initial pose: tool tip seated on the unloaded guide at X_w, normal to it.

    Raises ScenarioError naming ``field_name`` where the arm cannot reach."""
    target = tool_pose_from_transform(guide_rest_pose(config.beam, tool_location_m))
    try:
        return kinematics.solve_pose(target)
    except ValueError as error:
        raise ScenarioError(field_name, f"X_w = {tool_location_m} m: {error}") from None


def check_reach(scenario) -> None:
    """Refuses, before anything is simulated, pose-map locations (chapter 5) where the station
    cannot clamp: off the beam's free length (the rule ``validate`` applies to
    ``station.tool_location_m``) or out of the arm's reach in their initial pose.

    Checked: every candidate (``pose_map.first_location_m`` to ``last_location_m`` every
    ``location_step_m``), ``pose_map.replay_location_m`` and
    ``pose_map.evaluation_locations_m``; each also at the trial variation's contact tolerance
    either side (``variation.contact_location_tolerance_m``, where enabled), since a trial's
    guide may sit there.  Raises ScenarioError naming the field: a candidate names the bound
    of the range nearer to it."""
    beam = scenario.station.beam
    c = scenario.pose_map
    if c.first_location_m > c.last_location_m:
        raise ScenarioError("pose_map.last_location_m",
                            f"{c.last_location_m} m is below pose_map.first_location_m = "
                            f"{c.first_location_m} m")
    checks = []
    for x in c.candidate_locations_m():
        nearer = "first" if x - c.first_location_m <= c.last_location_m - x else "last"
        checks.append((f"pose_map.{nearer}_location_m", x,
                       f"candidate X_w = {x:g} m (of {c.first_location_m:g}-{c.last_location_m:g} m "
                       f"every {c.location_step_m:g} m)"))
    checks.append(("pose_map.replay_location_m", c.replay_location_m,
                   f"replay location X_w = {c.replay_location_m:g} m"))
    for x in c.evaluation_locations_m:
        checks.append(("pose_map.evaluation_locations_m", x, f"evaluation location X_w = {x:g} m"))
    variation = scenario.variation
    tolerance = variation.contact_location_tolerance_m if variation.enabled else 0.0
    lowest, highest = beam.clamp_length_m + 0.01, beam.length_m - 0.01
    kinematics = ArmKinematics()
    for name, x, what in checks:
        for at in ([x, x - tolerance, x + tolerance] if tolerance else [x]):
            if not lowest - 1e-12 <= at <= highest + 1e-12:
                raise ScenarioError(name, f"{what} is off the beam: the guide must be within its "
                                          f"free length [{lowest:.3f}, {highest:.3f}] m"
                                          + (f" (also {1e3 * tolerance:g} mm either side, the "
                                             "trial variation's contact tolerance)" if at != x else ""))
            try:
                kinematics.solve_pose(tool_pose_from_transform(guide_rest_pose(beam, at)))
            except ValueError as error:
                raise ScenarioError(name, f"{what}: {error}"
                                    + (f" (at {at:g} m, within the trial variation's contact "
                                       "tolerance)" if at != x else "")) from None


def arm_joint_stiffness(kinematics: ArmKinematics, config: StationConfig) -> np.ndarray:
    """Joint stiffnesses (N m/rad) that give the thesis's tool stiffness at the initial pose
    for ``config.arm.calibration_location_m`` (see ``ArmConfig``)."""
    arm = config.arm
    q = initial_joint_angles(kinematics, config, arm.calibration_location_m,
                             "station.arm.calibration_location_m")
    try:
        return joint_stiffness_for_tool_stiffness(
            kinematics.jacobian(q), arm.tool_stiffness_normal_N_per_mm * 1e3,
            arm.tool_stiffness_shear_N_per_mm * 1e3)
    except ValueError as error:
        raise ScenarioError("station.arm.tool_stiffness_shear_N_per_mm", str(error)) from None


CAMERA_FOV_DEG = 75.0  # Meshcat's default perspective camera, vertical field of view
CAMERA_DIRECTION = np.array([0.5, -0.85, 0.15])  # from the scene towards the camera (world)
ARM_REACH_M = 0.26  # the arm's links reach about this far behind its base (world -x)


def frame_camera(meshcat: Meshcat, config: StationConfig, fill: float = 0.7) -> None:
    """Points Meshcat's camera at the station so that the arm (base at the world origin) and
    the beam (up to ``mount_z_m + length_m``) take roughly ``fill`` of the view's height.
    The camera looks at the arm's plane (world x-z) from the front, 30 degrees round towards
    the beam's wide face (world +x) and a little from above."""
    beam = config.beam
    top = beam.mount_z_m + beam.length_m
    target = np.array([(beam.mount_x_m - ARM_REACH_M) / 2, 0.0, top / 2])
    distance = (top / 2 / fill) / np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    direction = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)
    meshcat.SetCameraPose(target + distance * direction, target)


@dataclass
class ClampStation(StationBase):
    """The built planar station (``StationBase``: its Diagram and handles) and its
    ``beam``: three joints, wrench [F_z, F_x, T_y]."""

    JOINTS: ClassVar[int] = 3
    WRENCH_CHANNELS: ClassVar[int] = 3
    NORMAL_AXIS: ClassVar[int] = 0

    beam: Beam = None

    @staticmethod
    def along_tool(distance_m: float) -> np.ndarray:
        """[normal, shear, pitch] of the tool: ``distance_m`` along its axis."""
        return np.array([distance_m, 0.0, 0.0])

    def nominal_joint_stiffness(self, q=None) -> np.ndarray:
        """The model's K_m = dW/dtheta of the station's joint sensor at joint angles q
        (default the nominal seat at ``config.tool_location_m``, where a controller believes
        the guide is; a trial's re-clamped guide is not known to it), 3 x 3 (rows [F_z, F_x, T_y], columns joints; N/rad, N m/rad):
        the workpiece's nominal tool-frame stiffness K_wp (``tool_frame_stiffness``) through
        the arm's kinematics.  A link-side sensor reads the angles past the joints'
        compliance, so the tool moves by J dtheta and K_m = K_wp J; a motor-side sensor also
        reads the joints' own deflection under the load, K_theta^-1 J^T dW, so
        K_m = K_wp J (I + K_theta^-1 J^T K_wp J)^-1.  What a user knows before touching the
        workpiece: the prior of ``stiffness.start: model``."""
        if q is None:
            q = initial_joint_angles(self.kinematics, self.config, self.config.tool_location_m,
                                     "station.tool_location_m")
        J = self.kinematics.jacobian(np.asarray(q, dtype=float))
        K_wp = tool_frame_stiffness(self.config.beam, self.config.tool_location_m)
        K_link = K_wp @ J
        if self.config.arm.joint_sensor == "link":
            return K_link
        compliance = np.diag(1.0 / self.joint_stiffness_Nm_per_rad)
        return K_link @ np.linalg.inv(np.eye(3) + compliance @ J.T @ K_link)


@dataclass
class PlanarPhysics(StationPhysics):
    """The planar station's physics in a builder (``StationPhysics``): the plant (arm, beam,
    weld), gravity compensation, the joints' friction and the beam's rest set-point; the
    servos' set-point ([q, v] of the three joints) left open; and the ``beam``."""

    beam: Beam = None


FRICTION_STICK_VELOCITY_RAD_PER_S = 1e-5  # the creep speed of a stuck joint at breakaway


def _add_joint_friction(plant: MultibodyPlant, arm: ModelInstanceIndex, config) -> None:
    """Harmonic-drive friction on each arm joint (``ArmConfig``), before Finalize: a second,
    PD-controlled actuator per joint with no stiffness, damping breakaway /
    ``FRICTION_STICK_VELOCITY_RAD_PER_S`` and its effort limited to the breakaway torque,
    so that SAP solves the stiction implicitly (a stuck joint creeps at most at that speed);
    the viscous term as the joint's damping, also implicit."""
    for name, coulomb, viscous in zip(ARM_JOINTS, config.joint_coulomb_friction_Nm,
                                      config.joint_viscous_friction_Nm_s_per_rad):
        joint = plant.GetJointByName(name, arm)
        joint.set_default_damping(joint.default_damping() + viscous)
        breakaway = coulomb * config.joint_breakaway_friction_ratio
        if breakaway > 0:
            actuator = plant.AddJointActuator(f"{name}_friction", joint, breakaway)
            actuator.set_controller_gains(PdControllerGains(
                p=0.0, d=breakaway / FRICTION_STICK_VELOCITY_RAD_PER_S))


def _connect_friction(builder: DiagramBuilder, plant: MultibodyPlant, arm, config, gravity):
    """Connects the arm's actuation (gravity compensation and, with friction, the Stribeck
    term on the servos) and returns the servo set-point input ([q, v], 6).

    In motion the friction falls from breakaway to Coulomb: the servo's feed-forward adds
    (breakaway - Coulomb) sat(v / Stribeck velocity) in the direction of motion, C++
    primitives only (MatrixGain, Saturation, Adder), so the closed loop pays no Python."""
    n = len(ARM_JOINTS)
    frictional = [i for i, c in enumerate(config.joint_coulomb_friction_Nm) if c > 0]
    if not frictional:
        builder.Connect(gravity.get_output_port_generalized_force(),
                        plant.get_actuation_input_port(arm))
        return plant.get_desired_state_input_port(arm)
    m = len(frictional)
    drop = np.array([config.joint_coulomb_friction_Nm[i] * (config.joint_breakaway_friction_ratio - 1)
                     for i in range(n)])
    # Stribeck: tau_i = clamp(v_i * drop_i / v_s, -drop_i, drop_i), from the arm's state.
    select_v = np.hstack([np.zeros((n, n)), np.diag(drop / config.joint_stribeck_velocity_rad_per_s)])
    gain = builder.AddNamedSystem("stribeck_gain", MatrixGain(select_v))
    saturation = builder.AddNamedSystem("stribeck", Saturation(-drop, drop))
    adder = builder.AddNamedSystem("servo_feedforward", Adder(2, n))
    builder.Connect(plant.get_state_output_port(arm), gain.get_input_port())
    builder.Connect(gain.get_output_port(), saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), adder.get_input_port(0))
    builder.Connect(gravity.get_output_port_generalized_force(), adder.get_input_port(1))
    # Actuation: the servos (actuator order: the servos, then the friction actuators).
    to_actuators = builder.AddNamedSystem("actuation", MatrixGain(np.vstack([np.eye(n), np.zeros((m, n))])))
    builder.Connect(adder.get_output_port(), to_actuators.get_input_port())
    builder.Connect(to_actuators.get_output_port(), plant.get_actuation_input_port(arm))
    # Desired state [q_d (n + m), v_d (n + m)]: the servos' from the set-point, the friction
    # actuators' 0 (no stiffness, so their q_d does not matter).
    spread = np.zeros((2 * (n + m), 2 * n))
    spread[:n, :n] = np.eye(n)
    spread[n + m:2 * n + m, n:] = np.eye(n)
    setpoint = builder.AddNamedSystem("servo_setpoint", MatrixGain(spread))
    builder.Connect(setpoint.get_output_port(), plant.get_desired_state_input_port(arm))
    return setpoint.get_input_port()


def _add_compliant_tool(plant: MultibodyPlant, arm: ModelInstanceIndex, tool_text: str,
                        config) -> ModelInstanceIndex:
    """The tool (``split_tool``'s, a model instance of its own, so that the arm's state and
    actuation keep their three joints) on a revolute joint about y, before Finalize: the
    pivot on the tool's axis ``config.tool_contact_pivot_m`` behind the contact (0: at the
    contact, the tool/guide interface; the tool's length: its root on the sensor face).  The
    torsion spring k = 1 / ``config.tool_contact_compliance_rad_per_Nm`` (N m/rad) is a
    PD-controlled actuator with desired state zero, solved implicitly by SAP as the beam's
    springs are; its damping 2 zeta sqrt(k I), I the tool's inertia about the pivot, zeta
    the servos' ``joint_damping_ratio`` (no published figure for either)."""
    (tool,) = Parser(plant).AddModelsFromString(tool_text, "sdf")
    body = plant.GetBodyByName("tool", tool)
    mount = plant.GetBodyByName("tool_mount", arm)
    tip = plant.GetFrameByName(TOOL_FRAME, tool).GetFixedPoseInBodyFrame().translation()
    length = float(np.linalg.norm(tip))
    pivot = config.tool_contact_pivot_m
    if pivot > length + 1e-12:
        raise ScenarioError("station.arm.tool_contact_pivot_m",
                            f"{pivot} m is behind the tool's root: the pivot lies on the tool, "
                            f"0 to its length {length:g} m behind the contact")
    X_BP = RigidTransform(tip * (1.0 - pivot / length))  # the pivot, in the tool's frame
    joint = plant.AddJoint(RevoluteJoint(
        TOOL_COMPLIANCE_JOINT,
        plant.AddFrame(FixedOffsetFrame("tool_pivot_on_mount", mount.body_frame(), X_BP)),
        plant.AddFrame(FixedOffsetFrame("tool_pivot", body.body_frame(), X_BP)),
        [0.0, 1.0, 0.0]))
    k = 1.0 / config.tool_contact_compliance_rad_per_Nm
    inertia = body.default_spatial_inertia().Shift(X_BP.translation()) \
        .CalcRotationalInertia().get_moments()[1]
    plant.AddJointActuator(TOOL_COMPLIANCE_JOINT, joint).set_controller_gains(
        PdControllerGains(p=k, d=2.0 * config.joint_damping_ratio * np.sqrt(k * inertia)))
    return tool


def _add_physics(builder: DiagramBuilder, config: StationConfig, trial: TrialDraw,
                 attach_tool: bool) -> PlanarPhysics:
    """The plant of the true station that ``config.world`` draws about the nominal
    ``config``: its beam, mount and clamp, the guide ``guide_offset_m`` from X_w (and the
    trial's offset on top), each servo's stiffness the nominal one times its factor, the
    arm's true links and tool (``planar_arm_text``), its joints' zero offsets and the F/T
    sensor's mounting.  Its ``joint_stiffness_Nm_per_rad`` is the true one; the gravity
    compensation is the model's, on the angles the arm reports; ``initial_joint_angles`` are
    the seat as the arm reports it (the true seat less the zero offsets)."""
    world = draw_world(config, config.world)
    true = world.station
    kinematics = ArmKinematics()
    true_arm = None if world.arm_is_nominal else planar_arm_text(
        world.link_length_errors_m, world.tool_mass_factor)
    true_kinematics = kinematics if true_arm is None else ArmKinematics(true_arm)
    stiffness = arm_joint_stiffness(kinematics, config) * np.asarray(world.joint_stiffness_factors)
    location = true.tool_location_m + world.guide_offset_m + trial.contact_offset_m
    q0 = initial_joint_angles(true_kinematics, true, location, "station.tool_location_m")
    zeros = np.asarray(world.joint_zero_offsets_rad)  # true angle - reported angle
    plant, scene_graph = add_plant(builder, true.time_step_s)
    if config.arm.tool_contact_compliance_rad_per_Nm > 0:
        arm_text, tool_text = split_tool(true_arm)
        arm = add_arm(plant, model_text=arm_text)
        tool = _add_compliant_tool(plant, arm, tool_text, config.arm)
    else:
        arm = tool = add_arm(plant, model_text=true_arm)
    beam = add_beam(plant, true.beam, location)
    tool_frame = plant.GetFrameByName(TOOL_FRAME, tool)
    if attach_tool:
        plant.AddWeldConstraint(tool_frame.body(), tool_frame.GetFixedPoseInBodyFrame(),
                                beam.guide_body, beam.X_BG)
    # Series-elastic servos: PD joint actuators; damping from the joint's own inertia.
    mass_matrix = true_kinematics.mass_matrix(q0)
    for i, name in enumerate(ARM_JOINTS):
        actuator = plant.GetJointActuatorByName(name, arm)
        k = stiffness[i]
        d = 2.0 * config.arm.joint_damping_ratio * np.sqrt(k * mass_matrix[i, i])
        actuator.set_controller_gains(PdControllerGains(p=k, d=d))
    _add_joint_friction(plant, arm, config.arm)
    plant.Finalize()
    plant.SetDefaultPositions(arm, q0)
    gravity = builder.AddNamedSystem("gravity_compensation", InverseDynamics(
        kinematics.plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    reported_state = with_offset(builder, plant.get_state_output_port(arm), np.r_[-zeros, 0 * zeros],
                                 "reported_joint_state")
    builder.Connect(reported_state, gravity.get_input_port_estimated_state())
    servo_setpoint = _connect_friction(builder, plant, arm, config.arm, gravity)
    # The servos close their loops on the angles they report: the true set-point is the
    # commanded one plus the zero offsets.
    servo_setpoint = offset_input(builder, servo_setpoint, np.r_[zeros, 0 * zeros],
                                  "servo_zero_offsets")
    beam_rest = builder.AddNamedSystem("beam_rest", ConstantVectorSource(
        np.zeros(2 * beam.num_springs)))
    builder.Connect(beam_rest.get_output_port(), plant.get_desired_state_input_port(beam.instance))
    if tool != arm:
        tool_rest = builder.AddNamedSystem("tool_compliance_rest", ConstantVectorSource(np.zeros(2)))
        builder.Connect(tool_rest.get_output_port(), plant.get_desired_state_input_port(tool))
    return PlanarPhysics(plant, scene_graph, arm, tool_frame, kinematics, q0 - zeros, stiffness,
                         servo_setpoint, beam.guide_body, beam.X_BG, beam.X_WG_rest,
                         reported_joint_state=reported_state,
                         sensor_mounting=sensor_mounting_map(world.sensor_mounting_rad),
                         beam=beam)


def MakeBarePlant(config: StationConfig) -> BarePlant:
    """The MultibodyPlant of ``MakeClampStation(config)``, with its gravity compensation and
    beam rest set-point (C++ systems only), and the servo set-point as the input."""
    builder = DiagramBuilder()
    physics = _add_physics(builder, config, nominal_draw(config), attach_tool=True)
    return make_bare_plant(physics, builder, "bare_plant", ClampStation)


def _same(values):
    """The planar station takes ``station.arm``'s and ``station.sensor``'s figures as they are."""
    return values


def MakeClampStation(config: StationConfig, meshcat: Meshcat | None = None,
                     attach_tool: bool = True, interface: str = "position",
                     trial: TrialDraw | None = None) -> ClampStation:
    """Builds the station for ``config`` (its ``tool_location_m`` is X_w).

    ``interface``: ``"position"`` (joint angle commands, with the minimum-move deadband and
    the velocity limits) or ``"velocity"`` (joint velocity commands, velocity limits only).
    ``trial``: one trial's variation (``drake_clamp.station.variation``), default nominal:
    the guide sits ``contact_offset_m`` from X_w (and the tool is seated on it there), each
    joint has its own deadband, and the F/T offset drifts.

    ``attach_tool=False`` leaves the tool free of the guide (for calibration probes of the
    arm or the beam alone).  With ``meshcat``, adds a MeshcatVisualizer and wrench arrows.

    .. pydrake_system::

        name: clamp_station
        input_ports:
        - joint_position_command (or joint_velocity_command)
        - external_force
        output_ports:
        - joint_setpoint
        - joint_position_measured
        - wrench_measured
        - wrench_true
        - wrench_saturated
        - tool_pose
        - beam_deflection
        - plant_state
        - reaction_forces
        - query_object
    """
    trial = trial or nominal_draw(config)
    builder = DiagramBuilder()
    physics = _add_physics(builder, config, trial, attach_tool)
    devices = add_devices(builder, physics, config, interface, DeviceFigures(
        per_joint=_same, per_channel=_same, channels=3,
        min_joint_move_rad=trial.min_joint_move_rad, ft_drift_per_s=trial.ft_drift_per_s,
        observer=StationObserver), SENSOR_JOINT)
    export_ports(builder, physics, devices)
    if meshcat is not None:
        add_visualizer(builder, physics, meshcat)
        frame_camera(meshcat, config)
        arrow = builder.AddNamedSystem("wrench_arrow", WrenchArrow(meshcat))
        builder.Connect(devices.observer.GetOutputPort("tool_pose"), arrow.GetInputPort("tool_pose"))
        builder.Connect(devices.sensors.GetOutputPort("wrench_measured"),
                        arrow.GetInputPort("wrench"))
    diagram = builder.Build()
    diagram.set_name("clamp_station")
    return ClampStation(diagram=diagram, plant=physics.plant, config=config,
                        kinematics=physics.kinematics,
                        initial_joint_angles=physics.initial_joint_angles,
                        joint_stiffness_Nm_per_rad=arm_joint_stiffness(physics.kinematics, config),
                        interface=interface, beam=physics.beam)

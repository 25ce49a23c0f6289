"""The spatial station (issue 22 item 3): the six-joint MICO with its compliant servos seated
on a workpiece in three dimensions, with the planar station's ports.  Docs: docs/spatial.md,
"The spatial station".  The planar station's sibling: what both share (the plant skeleton,
the devices, the ports, the bare plant, the initial state, the read-outs) is
``station.base``; here are the arm, the workpieces (``station.workpieces``) and the ports'
sizes.

``MakeSpatialStation(config)`` returns a ``SpatialStation`` whose ``diagram`` has the ports of
``station.MakeClampStation``, sized for six joints and six wrench channels:

input
  ``joint_position_command`` (6, rad) or ``joint_velocity_command`` (6, rad/s), the arm's
  DH joint angles (``arm6``); ``external_force`` (spatial forces on bodies, for probes)
output
  ``joint_position_measured`` (6), ``joint_setpoint`` (6)
  ``wrench_measured``, ``wrench_true`` [F_x, F_y, F_z, T_x, T_y, T_z] (N, N m): the wrench
      the tool applies to the workpiece at the tool-contact frame T's origin (the tool tip),
      expressed in T (z_T along the tool, into the workpiece: F_z > 0 pushes; x_T, y_T
      across it; at the seat x_T is world -z and y_T world +y)
  ``wrench_saturated`` (6): 1 on each channel whose raw reading is at the Mini45's
      calibrated range (ATI's SI-145-5: F_x, F_y 145 N; F_z 290 N; T_x, T_y, T_z 5 N m,
      ``station.sensor.full_scale`` through ``per_channel``), else 0
  ``tool_pose`` [x, y, z, roll, pitch, yaw] of T in the world (m, rad; ``RollPitchYaw``)
  ``beam_deflection`` [d_x, d_y, d_z, r_x, r_y, r_z]: the workpiece's contact frame's
      displacement from its rest pose, in that rest frame (the wrench's axes; m, rad
      rotation vector), for the panel as for the beam
  ``plant_state``, ``body_poses`` (the plant's, by body index: for a load applied on
      ``external_force`` at a body, e.g. the drill's), ``query_object``

Design:

* The arm: ``models/mico_6dof.sdf`` at ``arm6.planar_pose`` (joint 1 at 0, the tool at the
  planar station's seat and orientation), its base moved sideways by the curved wrist's
  lateral offset (65.5 mm at the thesis's pose) so that the tool tip lies in the planar
  station's plane (world y = 0).  Its servos: PD actuators (implicit in SAP) of the joint
  stiffnesses ``arm6.joint_stiffness_for_tool_stiffness`` at the thesis's pose, with the
  planar station's damping rule, and Kinova's gravity compensation (inverse dynamics of the
  arm's own model).  The arm's interface and sensors are the planar station's devices on
  six joints (per-joint figures of ``station.arm`` by actuator class, ``JOINT6_FROM_PLANAR``,
  ``per_joint``), and a six-axis F/T sensor (``devices.contact_wrench_map6``;
  ``SENSOR6_FROM_PLANAR``, ``per_channel``); the read-outs are ``devices.SpatialObserver``'s.
* The tool attached to the workpiece as the planar station attaches it to the guide: a SAP
  weld constraint between the tool-contact frame and the workpiece's contact frame
  (bolted-firm, thesis 3.1.1), solved implicitly (``spatial.seat: weld``, the default).
  With ``spatial.seat: foot`` the tool is a pressure foot instead (``add_pressure_foot``):
  a ring of point contacts against a pad on the workpiece, one-sided (it can lift off) with
  Coulomb friction for the shear, and the station has one more output, ``foot_contact``
  (``FootContact``: the foot's normal force, N, and its points in contact).
* The panel (``spatial.workpiece: panel``): the work location (x, y) sits at the arm's
  seat, the panel's normal along world -x (facing the tool), its clamp edge below along
  world y (the panel's x is world +z).  In the station the panel is *condensed* to its work
  location (``panel.add_condensed_panel``): the lattice's 6x6 compliance there (``panel.py``, linear
  statics) realized exactly in bending and twist by a chain of six PD-sprung joints,
  implicit under SAP, because the lattice itself cannot be simulated at any affordable step
  (its bushings are explicit force elements; the membrane modes reach ~1e5 rad/s: a plant
  of the lattice alone diverges at 1 ms, 0.2 ms, 50 us and 20 us).
* The beam (``spatial.workpiece: beam``): ``beam3d.add_beam3d`` (implicit PD springs) at
  ``station.tool_location_m``, the arm posed by ``planar_pose`` at the guide's rest pose.
* The time step: ``spatial.time_step_s`` (1 ms).  Every spring in the plant is implicit (the
  condensed panel's first mode is ~100 rad/s), but the tool's weld is a SAP constraint, and
  SAP regularizes it (near-rigid, beta = 0.1, fixed in Drake) into a spring of stiffness
  ~ 4 pi^2 / (beta^2 dt^2 w), w the Delassus estimate of the two bodies: at the planar
  station's 5 ms it is ~110 N/mm on the panel, soft beside the arm, and the seated F_x is
  31% low (56% with one cell's inertia); at 1 ms (~2.8 kN/mm) the seated forces are within
  1% of 0.25 ms (docs/spatial.md, "The time step").  The
  condensed panel's bodies carry the whole plate's inertia shape (scaled by their mass), which
  lowers w.  On the beam (light links) 1 ms is not converged: a 10 mm push's F_z is 22% below
  0.25 ms, so the station refuses to seat the tool on it (``BEAM_REFUSED``, a
  ``ScenarioError`` naming ``station.spatial.workpiece``); the beam's probes with the tool
  free (``attach_tool=False``, the calibration's) still run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import AddContactMaterial, Box, Meshcat, ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults, CoulombFriction, MultibodyPlant
from pydrake.systems.framework import LeafSystem
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_clamp.scenario import ScenarioError, StationConfig
from drake_clamp.scenario.world import draw_world
from drake_clamp.station import arm6
from drake_clamp.station.base import (BarePlant, DeviceFigures, StationBase, StationPhysics,
                                      add_devices, add_plant, add_visualizer, export_ports,
                                      make_bare_plant, offset_input, with_offset)
from drake_clamp.station.devices import SpatialObserver, contact_wrench_map6
from drake_clamp.station.panel import CondensedPanel
from drake_clamp.station.statics import generalized_stiffness, point_compliance
from drake_clamp.station.workpieces import workpiece_kind

# Which of the planar arm's per-joint figures (shoulder, elbow, wrist) each of the six
# joints takes, by actuator class: joints 1-3 are KA-75+ (joint 1 the shoulder's, joint 3
# the elbow's), joints 4-6 KA-58 (the wrist's).
JOINT6_FROM_PLANAR = (0, 0, 1, 2, 2, 2)
# Which of the planar sensor's channels [F_z, F_x, T_y] each six-axis channel
# [F_x, F_y, F_z, T_x, T_y, T_z] takes (accuracy, full scale, resolution, drift): the
# Mini45's forces across the tool are its F_x's, its torques its T_y's.  For the full scale
# this is ATI's SI-145-5 calibration by axis (F_x, F_y 145 N; F_z 290 N; T_x, T_y, T_z
# 5 N m); for the accuracy and resolution it is an assumption for F_y, T_x and T_z, which
# the thesis's sensor section does not quote.
SENSOR6_FROM_PLANAR = (1, 1, 0, 2, 2, 2)


def per_joint(values) -> np.ndarray:
    """A planar per-joint figure (three values, or one) on the six joints
    (``JOINT6_FROM_PLANAR``)."""
    values = np.broadcast_to(np.asarray(values, dtype=float), (3,))
    return values[list(JOINT6_FROM_PLANAR)]


def per_channel(values) -> np.ndarray:
    """A planar per-channel sensor figure ([F_z, F_x, T_y]) on the six wrench channels
    (``SENSOR6_FROM_PLANAR``)."""
    return np.asarray(values, dtype=float)[list(SENSOR6_FROM_PLANAR)]


# --- the station -----------------------------------------------------------------------

class Arm6Kinematics:
    """The six-joint arm's kinematics for the experiments (``push_command``): ``jacobian(q)``
    is ``arm6.jacobian`` (rows [v_x, v_y, v_z, w_x, w_y, w_z] of T, in T)."""

    @staticmethod
    def jacobian(q):
        return arm6.jacobian(q)


@dataclass
class SpatialStation(StationBase):
    """The built spatial station (``StationBase``: its Diagram and handles, for six joints
    and six wrench channels) and the workpiece's contact frame: ``X_BC`` on
    ``contact_body`` (the workpiece body the tool is welded to)."""

    JOINTS: ClassVar[int] = 6
    WRENCH_CHANNELS: ClassVar[int] = 6
    NORMAL_AXIS: ClassVar[int] = 2

    contact_body: object = None
    X_BC: RigidTransform = None
    gravity_model: MultibodyPlant | None = None  # kept alive: InverseDynamics refers to it

    @staticmethod
    def along_tool(distance_m: float) -> np.ndarray:
        """[v_x, v_y, v_z, w_x, w_y, w_z] of the tool-contact frame (z_T the tool's axis):
        ``distance_m`` along z_T."""
        return np.array([0.0, 0.0, distance_m, 0, 0, 0])

    def seated_compliance(self, plant_context) -> np.ndarray:
        """The seated tool's 6 x 6 compliance at the tool-contact frame T (at the plant's
        positions in ``plant_context``): the arm's servos and the workpiece in series (the
        weld joins them), [dp; dphi] (m, rad) per [F; T] (N, N m) applied by the tool, in T:
        the sensor's channel order.  Linear statics of the plant's own springs
        (``statics.point_compliance``), gravity's geometric stiffness left out."""
        plant = self.plant
        K = generalized_stiffness(plant, plant_context)
        tool = plant.GetFrameByName(arm6.TOOL_FRAME)
        C_W = (point_compliance(plant, plant_context, tool, np.zeros(3), K)
               + point_compliance(plant, plant_context, self.contact_body.body_frame(),
                                  self.X_BC.translation(), K))
        R_TW = tool.CalcPoseInWorld(plant_context).rotation().inverse().matrix()
        rotate = np.kron(np.eye(2), R_TW)
        C_T = rotate @ C_W @ rotate.T  # [rotation; translation] order, in T
        order = [3, 4, 5, 0, 1, 2]
        return C_T[np.ix_(order, order)]


def seat_pose(config: StationConfig) -> tuple[np.ndarray, RigidTransform]:
    """The arm's DH angles at the seat and its base's pose X_WB: ``planar_pose`` at the
    planar station's seat (the thesis's for the panel; the guide's rest pose at
    ``tool_location_m`` for the beam: ``workpieces.WorkpieceKind.seat``), the base moved
    along world y by the wrist's lateral offset so that the tool tip is at y = 0."""
    q0 = workpiece_kind(config).seat(config)
    lateral = arm6.forward_kinematics(q0)[1, 3]
    return q0, RigidTransform([0.0, -lateral, 0.0])


def spatial_joint_stiffness(config: StationConfig) -> np.ndarray:
    """The six joints' stiffnesses (N m/rad): the thesis's tool stiffness at the thesis's
    pose (``arm6.joint_stiffness_for_tool_stiffness``)."""
    arm = config.arm
    return arm6.joint_stiffness_for_tool_stiffness(
        arm6.jacobian(arm6.planar_pose()), arm.tool_stiffness_normal_N_per_mm * 1e3,
        arm.tool_stiffness_shear_N_per_mm * 1e3)


@dataclass
class SpatialPhysics(StationPhysics):
    """The spatial station's physics in a builder (``StationPhysics``), the panel's
    ``chain`` (None on the beam) and the arm model its gravity compensation refers to."""

    chain: CondensedPanel | None = None
    gravity_model: MultibodyPlant | None = None


BEAM_REFUSED = ("the 3-D beam is refused with the tool seated: its push has not converged at "
                "the 1 ms step (F_z 22% below 0.25 ms, the shear 4 times off; docs/spatial.md, "
                "\"Push\")")
FOOT_BALL_RADIUS_M = 1e-3  # each of the foot's contact points is a ball of this radius
FOOT_PAD = "foot_pad"  # the workpiece's collision geometry under the foot


def add_pressure_foot(plant: MultibodyPlant, spatial, tool_frame, contact_body,
                      X_BC: RigidTransform) -> None:
    """The ``foot`` seat (``station.spatial.seat``): ``spatial.foot_points`` balls of
    ``FOOT_BALL_RADIUS_M`` on the tool body, evenly on a ring of ``spatial.foot_radius_m``
    about the tool's axis, their lowest points in T's x-y plane, against a box on
    ``contact_body`` whose face is C's x-y plane (``X_BC``; the material on C's +z side).
    Point contact under SAP: one-sided (it pushes, never pulls), each point
    ``foot_stiffness_N_per_m / foot_points`` stiff, Coulomb friction ``foot_friction``.
    Seated, the tool frame T and the contact frame C coincide, so the foot just touches."""
    n, rho = spatial.foot_points, FOOT_BALL_RADIUS_M
    props = ProximityProperties()
    AddContactMaterial(point_stiffness=spatial.foot_stiffness_N_per_m / n,
                       friction=CoulombFriction(spatial.foot_friction, spatial.foot_friction),
                       properties=props)
    X_BT = tool_frame.GetFixedPoseInBodyFrame()
    for k in range(n):
        angle = 2 * np.pi * k / n
        p_TBall = [spatial.foot_radius_m * np.cos(angle), spatial.foot_radius_m * np.sin(angle),
                   -rho]
        plant.RegisterCollisionGeometry(tool_frame.body(), X_BT @ RigidTransform(p_TBall),
                                        Sphere(rho), f"foot_{k}", props)
    side, depth = 4 * (spatial.foot_radius_m + rho), 1e-3
    plant.RegisterCollisionGeometry(contact_body, X_BC @ RigidTransform([0, 0, depth / 2]),
                                    Box(side, side, depth), FOOT_PAD, props)


class FootContact(LeafSystem):
    """The pressure foot's contact (``seat: foot``) from the plant's contact results.

    .. pydrake_system::

        name: FootContact
        input_ports:
        - contact_results
        output_ports:
        - foot_contact

    ``foot_contact`` (2): [the normal force of every point contact there is, summed (N;
    in this plant only the foot touches anything), the number of points in contact]."""

    def __init__(self):
        super().__init__()
        self._results = self.DeclareAbstractInputPort("contact_results",
                                                      AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("foot_contact", 2, self._calc)

    def _calc(self, context, output):
        results = self._results.Eval(context)
        normal = 0.0
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            normal += abs(float(np.dot(info.contact_force(), info.point_pair().nhat_BA_W)))
        output.SetFromVector([normal, results.num_point_pair_contacts()])


def _add_physics(builder: DiagramBuilder, config: StationConfig,
                 attach_tool: bool) -> SpatialPhysics:
    """Adds the spatial station's physics (C++ systems only) to ``builder``: the plant with
    the arm seated on the workpiece (``workpieces``), the arm's gravity compensation and the
    workpiece's rest set-point; the arm's servo set-point
    (``plant.get_desired_state_input_port(arm)``) is left for the caller."""
    arm_cfg = config.arm
    if any(arm_cfg.joint_coulomb_friction_Nm) or any(arm_cfg.joint_viscous_friction_Nm_s_per_rad):
        raise ScenarioError("station.arm.joint_coulomb_friction_Nm",
                            "the spatial station models no joint friction yet")
    spatial = config.spatial
    workpiece_type = workpiece_kind(config)
    if attach_tool and workpiece_type.name == "beam":
        raise ScenarioError("station.spatial.workpiece", BEAM_REFUSED)
    world = draw_world(config, config.world)  # only the physics reads it
    zeros = np.asarray(world.joint_zero_offsets_rad)  # true angle - reported angle
    q0, X_WB = seat_pose(config)  # the nominal seat, as the arm reports it
    q0_true = q0 + zeros
    stiffness = spatial_joint_stiffness(config) * np.asarray(world.joint_stiffness_factors)
    plant, scene_graph = add_plant(builder, spatial.time_step_s)
    arm = arm6.add_arm6(plant, X_WB)
    tool_frame = plant.GetFrameByName(arm6.TOOL_FRAME, arm)
    X_WT = X_WB @ RigidTransform(arm6.forward_kinematics(q0_true))  # where the tool really is
    workpiece = workpiece_type.add(plant, world.station, X_WT)
    contact_body, X_BC = workpiece.contact_body, workpiece.X_BC
    if attach_tool and spatial.seat == "weld":
        plant.AddWeldConstraint(tool_frame.body(), tool_frame.GetFixedPoseInBodyFrame(),
                                contact_body, X_BC)
    elif attach_tool:
        add_pressure_foot(plant, spatial, tool_frame, contact_body, X_BC)
    arm6.set_servo_gains(plant, arm, stiffness, q0_true, arm_cfg.joint_damping_ratio)
    plant.Finalize()
    plant.SetDefaultPositions(arm, q0_true)
    model = MultibodyPlant(0.0)
    arm6.add_arm6(model)
    model.Finalize()
    gravity = builder.AddNamedSystem("gravity_compensation", InverseDynamics(
        model, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    builder.Connect(plant.get_state_output_port(arm), gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port_generalized_force(), plant.get_actuation_input_port(arm))
    rest = builder.AddNamedSystem("workpiece_rest", ConstantVectorSource(
        np.zeros(workpiece.rest_size)))
    builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(workpiece.instance))
    X_WC_rest = plant.CalcRelativeTransform(plant.CreateDefaultContext(), plant.world_frame(),
                                            contact_body.body_frame()) @ X_BC
    reported_state = with_offset(builder, plant.get_state_output_port(arm),
                                 np.r_[-zeros, 0 * zeros], "reported_joint_state")
    servo_setpoint = offset_input(builder, plant.get_desired_state_input_port(arm),
                                  np.r_[zeros, 0 * zeros], "servo_zero_offsets")
    return SpatialPhysics(plant, scene_graph, arm, tool_frame, Arm6Kinematics(), q0, stiffness,
                          servo_setpoint, contact_body, X_BC, X_WC_rest,
                          reported_joint_state=reported_state, chain=workpiece.chain,
                          gravity_model=model)


def MakeSpatialBarePlant(config: StationConfig) -> BarePlant:
    """The MultibodyPlant of ``MakeSpatialStation(config)`` with its gravity compensation
    and workpiece rest set-point (C++ systems only), the servos' set-point [q, v] (6 + 6)
    as the input ``desired_state``: the spatial ``station.MakeBarePlant``."""
    builder = DiagramBuilder()
    physics = _add_physics(builder, config, attach_tool=True)
    return make_bare_plant(physics, builder, "spatial_bare_plant", SpatialStation,
                           physics.gravity_model)


def MakeSpatialStation(config: StationConfig, meshcat: Meshcat | None = None,
                       attach_tool: bool = True, interface: str = "position",
                       trial=None) -> SpatialStation:
    """Builds the spatial station for ``config`` (``config.spatial``; module docstring).

    ``attach_tool=False`` leaves the tool free of the workpiece (calibration probes).
    ``trial``: accepted for the runner's signature; the spatial station has no trial
    variation yet (a non-nominal draw is refused).

    .. pydrake_system::

        name: spatial_station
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
        - body_poses
        - query_object
        - foot_contact (seat: foot)
    """
    if trial is not None and (trial.contact_offset_m or any(trial.ft_drift_per_s)):
        raise ScenarioError("variation.enabled", "the spatial station has no trial variation yet")
    arm_cfg = config.arm
    builder = DiagramBuilder()
    physics = _add_physics(builder, config, attach_tool)
    devices = add_devices(builder, physics, config, interface, DeviceFigures(
        per_joint=per_joint, per_channel=per_channel, channels=6,
        min_joint_move_rad=per_joint(trial.min_joint_move_rad if trial is not None
                                     else arm_cfg.min_joint_move_rad),
        ft_drift_per_s=np.zeros(6), observer=SpatialObserver,
        wrench_map=contact_wrench_map6), arm6.SENSOR_JOINT)
    export_ports(builder, physics, devices, body_poses=True)
    if attach_tool and config.spatial.seat == "foot":
        foot = builder.AddNamedSystem("foot_contact", FootContact())
        builder.Connect(physics.plant.get_contact_results_output_port(),
                        foot.get_input_port())
        builder.ExportOutput(foot.get_output_port(), "foot_contact")
    if meshcat is not None:
        add_visualizer(builder, physics, meshcat)
    diagram = builder.Build()
    diagram.set_name("spatial_station")
    return SpatialStation(diagram=diagram, plant=physics.plant, config=config,
                          kinematics=physics.kinematics,
                          initial_joint_angles=physics.initial_joint_angles,
                          joint_stiffness_Nm_per_rad=spatial_joint_stiffness(config),
                          interface=interface, contact_body=physics.contact_body,
                          X_BC=physics.X_BC, gravity_model=physics.gravity_model)

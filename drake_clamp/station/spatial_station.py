"""The spatial station (issue 22 item 3): the six-joint MICO with its compliant servos seated
on a workpiece in three dimensions, with the planar station's ports.  Docs: docs/spatial.md,
"The spatial station".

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
  six joints (per-joint figures of ``station.arm`` by actuator class, ``JOINT6_FROM_PLANAR``),
  and a six-axis F/T sensor (``devices.contact_wrench_map6``; ``SENSOR6_FROM_PLANAR``).
* The tool attached to the workpiece as the planar station attaches it to the guide: a SAP
  weld constraint between the tool-contact frame and the workpiece's contact frame
  (bolted-firm, thesis 3.1.1), solved implicitly.
* The panel (``spatial.workpiece: panel``): the work location (x, y) sits at the arm's
  seat, the panel's normal along world -x (facing the tool), its clamp edge below along
  world y (the panel's x is world +z).  In the station the panel is *condensed* to its work
  location (``condensed_panel``): the lattice's 6x6 compliance there (``panel.py``, linear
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
  0.25 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import (FixedOffsetFrame, PrismaticJoint, RevoluteJoint,
                                    SpatialInertia, UnitInertia, PdControllerGains)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_clamp.scenario import ScenarioError, StationConfig
from drake_clamp.station import arm6
from drake_clamp.station.beam import guide_rest_pose
from drake_clamp.station.beam3d import add_beam3d
from drake_clamp.station.devices import (ArmInterface, StationSensors, calibration_error_matrix,
                                         contact_wrench_map6)
from drake_clamp.station.panel import add_panel, PANEL_COLOR
from drake_clamp.station.statics import point_compliance, generalized_stiffness
from drake_clamp.station.station import BarePlant, add_sensors

# Which of the planar arm's per-joint figures (shoulder, elbow, wrist) each of the six
# joints takes, by actuator class: joints 1-3 are KA-75+ (joint 1 the shoulder's, joint 3
# the elbow's), joints 4-6 KA-58 (the wrist's).
JOINT6_FROM_PLANAR = (0, 0, 1, 2, 2, 2)
# Which of the planar sensor's channels [F_z, F_x, T_y] each six-axis channel
# [F_x, F_y, F_z, T_x, T_y, T_z] takes (accuracy, full scale, resolution, drift): the
# Mini45's forces across the tool are its F_x's, its torques its T_y's (an assumption for
# T_z, which the thesis's sensor section does not quote).
SENSOR6_FROM_PLANAR = (1, 1, 0, 2, 2, 2)
# The panel's frame P in the world: P's x (along, from the clamp) world +z, P's y world +y,
# P's normal z world -x (facing the tool, whose z_T is world +x).
R_WP = RotationMatrix(np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]))


def _per_joint(values) -> np.ndarray:
    values = np.broadcast_to(np.asarray(values, dtype=float), (3,))
    return values[list(JOINT6_FROM_PLANAR)]


def _per_channel(values) -> np.ndarray:
    return np.asarray(values, dtype=float)[list(SENSOR6_FROM_PLANAR)]


# --- the condensed panel ---------------------------------------------------------------

def panel_compliance(config, x_m: float, y_m: float) -> np.ndarray:
    """The lattice panel's 6x6 compliance at the work location (x, y) on its mid-surface,
    [rotation; translation] per [torque; force], in the panel's frame P (``panel.py``'s
    linear statics)."""
    plant = MultibodyPlant(0.0)
    panel = add_panel(plant, config)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    body, p_BQ = panel.locate(x_m, y_m)
    return point_compliance(plant, context, body.body_frame(), p_BQ,
                            generalized_stiffness(plant, context))


@dataclass(frozen=True)
class CondensedPanel:
    """The chain that stands for the panel at one work location (in P, at the location's
    mid-surface point Q): prismatic x and y and a revolute about z at Q (the membrane,
    their compliances the lattice's diagonal), two revolutes about the in-plane
    eigen-axes ``axes`` of the slope compliance through a pivot at Q - ``pivot_offset_m``,
    and a prismatic along the normal: stiffnesses ``stiffness`` (N/m, N m/rad, in that
    order).  Its compliance (``compliance``) equals the lattice's in the bending block
    (slopes and normal deflection, their couplings included) exactly."""

    stiffness: np.ndarray  # 6: ux, uy, rz, r_e1, r_e2, w
    axes: np.ndarray  # 2 x 3, e1 and e2 (rows), in P
    pivot_offset_m: np.ndarray  # r = Q - pivot, in P (in-plane)

    def columns(self) -> np.ndarray:
        """6 x 6: each joint's unit motion of Q, [rotation; translation] in P (columns)."""
        cols = np.zeros((6, 6))
        cols[3, 0] = cols[4, 1] = cols[2, 2] = cols[5, 5] = 1.0
        for i, e in enumerate(self.axes):
            cols[:3, 3 + i] = e
            cols[3:, 3 + i] = np.cross(e, self.pivot_offset_m)
        return cols

    def compliance(self) -> np.ndarray:
        cols = self.columns()
        return cols @ np.diag(1.0 / self.stiffness) @ cols.T


def condense_panel(C: np.ndarray) -> CondensedPanel:
    """The chain (``CondensedPanel``) for the compliance ``C`` (``panel_compliance``)."""
    C_rr = C[:2, :2]
    c, V = np.linalg.eigh(C_rr)
    axes = np.array([[V[0, i], V[1, i], 0.0] for i in range(2)])
    coupling = C[:2, 5]
    g = np.array([axes[i, :2] @ coupling / c[i] for i in range(2)])
    # (e_i x r)_z = e_x r_y - e_y r_x = g_i
    A = np.array([[-axes[i, 1], axes[i, 0]] for i in range(2)])
    r = np.linalg.solve(A, g)
    normal = C[5, 5] - float(np.sum(c * g ** 2))
    if normal <= 0:
        raise ValueError(f"panel compliance not condensable (normal remainder {normal})")
    stiffness = np.array([1 / C[3, 3], 1 / C[4, 4], 1 / C[2, 2], 1 / c[0], 1 / c[1], 1 / normal])
    return CondensedPanel(stiffness, axes, np.array([r[0], r[1], 0.0]))


def add_condensed_panel(plant: MultibodyPlant, config, x_m: float, y_m: float,
                        X_WP: RigidTransform, mass_fraction: float):
    """Adds the condensed panel (before Finalize) and returns (model instance, contact body,
    X_BQ the mid-surface point Q in the contact body (its origin), the chain).  The joints'
    PD gains are the chain's stiffnesses, damping ``damping_time_constant_s`` times them;
    their desired state is 0 (connect it).  The whole panel is drawn fixed (illustration)."""
    chain = condense_panel(panel_compliance(config, x_m, y_m))
    instance = plant.AddModelInstance("panel")
    t = config.thickness_m
    mass = config.density_kg_per_m3 * config.length_m * config.width_m * t * mass_fraction
    X_WQ = X_WP @ RigidTransform([x_m, y_m, 0.0])
    world = plant.world_frame()
    parent = plant.AddFrame(FixedOffsetFrame("panel_location", world, X_WQ))
    pivot = RigidTransform(-chain.pivot_offset_m)  # the pivot in a body at Q (P's axes)
    light = 1e-3 * mass
    specs = [("panel_ux", "prismatic", [1, 0, 0], None), ("panel_uy", "prismatic", [0, 1, 0], None),
             ("panel_rz", "revolute", [0, 0, 1], None),
             ("panel_r1", "revolute", chain.axes[0], pivot),
             ("panel_r2", "revolute", chain.axes[1], pivot),
             ("panel_w", "prismatic", [0, 0, 1], None)]
    body = None
    for k, (name, kind, axis, offset) in enumerate(specs):
        m = mass if k == len(specs) - 1 else light
        body = plant.AddRigidBody(f"{name}_body", instance,
                                  SpatialInertia(m, [0, 0, 0], UnitInertia.SolidBox(
                                      config.length_m, config.width_m, t)))
        if offset is None:
            frame_parent, frame_child = parent, body.body_frame()
        else:
            frame_parent = plant.AddFrame(FixedOffsetFrame(f"{name}_pivot_P", parent, offset))
            frame_child = plant.AddFrame(FixedOffsetFrame(f"{name}_pivot_C", body.body_frame(), offset))
        Joint = PrismaticJoint if kind == "prismatic" else RevoluteJoint
        joint = plant.AddJoint(Joint(name, frame_parent, frame_child, np.asarray(axis, float)))
        actuator = plant.AddJointActuator(name, joint, np.inf)
        gain = float(chain.stiffness[k])
        actuator.set_controller_gains(PdControllerGains(
            p=gain, d=config.damping_time_constant_s * gain))
        parent = body.body_frame()
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(
            plant.world_body(), X_WP @ RigidTransform([config.length_m / 2, 0, 0]),
            Box(config.length_m, config.width_m, t), "panel_visual", PANEL_COLOR)
        plant.RegisterVisualGeometry(body, RigidTransform([0, 0, t / 2]), Box(0.02, 0.02, 0.002),
                                     "panel_contact_visual", np.array([0.9, 0.5, 0.1, 1.0]))
    return instance, body, chain


# --- the observer ----------------------------------------------------------------------

class SpatialObserver(LeafSystem):
    """``tool_pose`` [x, y, z, roll, pitch, yaw] of the tool-contact frame and
    ``beam_deflection`` [d; rotation vector] of the workpiece's contact frame from its rest
    pose, in that rest frame; evaluated only on demand."""

    def __init__(self, tool_body_index, X_BT, contact_body_index, X_BC, X_WC_rest):
        super().__init__()
        self._tool = (int(tool_body_index), X_BT)
        self._contact = (int(contact_body_index), X_BC)
        self._rest_inv = X_WC_rest.inverse()
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("tool_pose", 6, self._calc_tool)
        self.DeclareVectorOutputPort("beam_deflection", 6, self._calc_deflection)

    def _calc_tool(self, context, output):
        index, X_BT = self._tool
        X = self._poses.Eval(context)[index] @ X_BT
        output.SetFromVector(np.r_[X.translation(), RollPitchYaw(X.rotation()).vector()])

    def _calc_deflection(self, context, output):
        index, X_BC = self._contact
        X = self._rest_inv @ self._poses.Eval(context)[index] @ X_BC
        aa = X.rotation().ToAngleAxis()
        output.SetFromVector(np.r_[X.translation(), aa.angle() * aa.axis()])


# --- the station -----------------------------------------------------------------------

class Arm6Kinematics:
    """The six-joint arm's kinematics for the experiments (``push_command``): ``jacobian(q)``
    is ``arm6.jacobian`` (rows [v_x, v_y, v_z, w_x, w_y, w_z] of T, in T)."""

    @staticmethod
    def jacobian(q):
        return arm6.jacobian(q)

    @staticmethod
    def forward_kinematics(q):
        return arm6.forward_kinematics(q)


@dataclass
class SpatialStation:
    """The built spatial station (``ClampStation``'s fields, for six joints)."""

    diagram: Diagram
    plant: MultibodyPlant
    config: StationConfig
    kinematics: Arm6Kinematics
    initial_joint_angles: np.ndarray
    joint_stiffness_Nm_per_rad: np.ndarray
    interface: str
    X_WB: RigidTransform  # the arm's base in the world
    contact_body: object  # the workpiece body the tool is welded to
    X_BC: RigidTransform  # the workpiece's contact frame in that body
    workpiece: str
    panel_chain: CondensedPanel | None = None
    gravity_model: MultibodyPlant | None = None  # kept alive: InverseDynamics refers to it
    kind: str = "spatial"

    def set_initial_state(self, root_context: Context, seed: int | None = None) -> None:
        context = self.diagram.GetMyMutableContextFromRoot(root_context)
        self.diagram.SetRandomContext(
            context, RandomGenerator(self.config.sensor.seed if seed is None else seed))

    def create_initialized_context(self, seed: int | None = None) -> Context:
        context = self.diagram.CreateDefaultContext()
        self.set_initial_state(context, seed)
        return context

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

    def readouts(self, plant_positions: np.ndarray) -> dict[str, np.ndarray]:
        """``tool_pose`` and ``beam_deflection`` at each row of ``plant_positions``, (n, 6)."""
        context = self.diagram.CreateDefaultContext()
        plant_context = self.diagram.GetMutableSubsystemContext(self.plant, context)
        names = ("tool_pose", "beam_deflection")
        ports = [self.diagram.GetOutputPort(name) for name in names]
        values = {name: np.empty((len(plant_positions), 6)) for name in names}
        for k, q in enumerate(plant_positions):
            self.plant.SetPositions(plant_context, q)
            for name, port in zip(names, ports):
                values[name][k] = port.Eval(context)
        return values


def seat_pose(config: StationConfig) -> tuple[np.ndarray, RigidTransform]:
    """The arm's DH angles at the seat and its base's pose X_WB: ``planar_pose`` at the
    planar station's seat (the thesis's for the panel; the guide's rest pose at
    ``tool_location_m`` for the beam), the base moved along world y by the wrist's lateral
    offset so that the tool tip is at y = 0."""
    if config.spatial.workpiece == "beam":
        X = guide_rest_pose(config.beam, config.tool_location_m)
        p = X.translation()
        try:
            q0 = arm6.planar_pose((p[0], p[2]), X.rotation().matrix())
        except ValueError as error:
            raise ScenarioError("station.tool_location_m", str(error)) from None
    else:
        q0 = arm6.planar_pose()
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
class _SpatialPhysics:
    """What ``_add_spatial_physics`` added: the plant and what the station wires to it."""

    plant: MultibodyPlant
    scene_graph: object
    arm: object  # the arm's model instance
    tool_frame: object
    q0: np.ndarray
    X_WB: RigidTransform
    stiffness: np.ndarray
    contact_body: object
    X_BC: RigidTransform
    X_WC_rest: RigidTransform
    chain: CondensedPanel | None
    gravity_model: MultibodyPlant


def _add_spatial_physics(builder: DiagramBuilder, config: StationConfig,
                         attach_tool: bool) -> _SpatialPhysics:
    """Adds the spatial station's physics (C++ systems only) to ``builder``: the plant with
    the arm seated on the workpiece, the arm's gravity compensation and the workpiece's rest
    set-point; the arm's servo set-point (``plant.get_desired_state_input_port(arm)``) is
    left for the caller."""
    arm_cfg = config.arm
    if any(arm_cfg.joint_coulomb_friction_Nm) or any(arm_cfg.joint_viscous_friction_Nm_s_per_rad):
        raise ScenarioError("station.arm.joint_coulomb_friction_Nm",
                            "the spatial station models no joint friction yet")
    spatial = config.spatial
    q0, X_WB = seat_pose(config)
    stiffness = spatial_joint_stiffness(config)
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=spatial.time_step_s, discrete_contact_approximation="sap"),
        builder)
    arm = arm6.add_arm6(plant, X_WB)
    tool_frame = plant.GetFrameByName(arm6.TOOL_FRAME, arm)
    X_WT = X_WB @ RigidTransform(arm6.forward_kinematics(q0))
    chain = None
    if spatial.workpiece == "beam":
        beam = add_beam3d(plant, config.beam, config.tool_location_m)
        contact_body, X_BC, instance = beam.guide_body, beam.X_BG, beam.instance
        rest_size = 2 * beam.num_springs
    else:
        panel = spatial.panel
        X_PQs = RigidTransform([spatial.location_x_m, spatial.location_y_m,
                                panel.thickness_m / 2])
        X_WP = RigidTransform(R_WP, X_WT.translation()) @ X_PQs.inverse()
        instance, contact_body, chain = add_condensed_panel(
            plant, panel, spatial.location_x_m, spatial.location_y_m, X_WP,
            spatial.panel_mass_fraction)
        # The contact frame: on the surface facing the tool, oriented as the tool's frame.
        X_BC = RigidTransform(R_WP.inverse() @ X_WT.rotation(), [0, 0, panel.thickness_m / 2])
        rest_size = 12
    if attach_tool:
        plant.AddWeldConstraint(tool_frame.body(), tool_frame.GetFixedPoseInBodyFrame(),
                                contact_body, X_BC)
    arm6.set_servo_gains(plant, arm, stiffness, q0, arm_cfg.joint_damping_ratio)
    plant.Finalize()
    plant.SetDefaultPositions(arm, q0)
    model = MultibodyPlant(0.0)
    arm6.add_arm6(model)
    model.Finalize()
    gravity = builder.AddNamedSystem("gravity_compensation", InverseDynamics(
        model, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    builder.Connect(plant.get_state_output_port(arm), gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port_generalized_force(), plant.get_actuation_input_port(arm))
    rest = builder.AddNamedSystem("workpiece_rest", ConstantVectorSource(np.zeros(rest_size)))
    builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(instance))
    X_WC_rest = plant.CalcRelativeTransform(plant.CreateDefaultContext(), plant.world_frame(),
                                            contact_body.body_frame()) @ X_BC
    return _SpatialPhysics(plant, scene_graph, arm, tool_frame, q0, X_WB, stiffness,
                           contact_body, X_BC, X_WC_rest, chain, model)


def MakeSpatialBarePlant(config: StationConfig) -> BarePlant:
    """The MultibodyPlant of ``MakeSpatialStation(config)`` with its gravity compensation
    and workpiece rest set-point (C++ systems only), the servos' set-point [q, v] (6 + 6)
    as the input ``desired_state``: the spatial ``station.MakeBarePlant``."""
    builder = DiagramBuilder()
    physics = _add_spatial_physics(builder, config, attach_tool=True)
    builder.ExportInput(physics.plant.get_desired_state_input_port(physics.arm), "desired_state")
    builder.ExportOutput(physics.plant.get_state_output_port(), "plant_state")
    diagram = builder.Build()
    diagram.set_name("spatial_bare_plant")
    return BarePlant(diagram, physics.plant, Arm6Kinematics(), physics.q0,
                     physics.gravity_model)


def MakeSpatialStation(config: StationConfig, meshcat: Meshcat | None = None,
                       attach_tool: bool = True, interface: str = "position",
                       trial=None) -> SpatialStation:
    """Builds the spatial station for ``config`` (``config.spatial``; module docstring).

    ``attach_tool=False`` leaves the tool free of the workpiece (calibration probes).
    ``trial``: accepted for the runner's signature; the spatial station has no trial
    variation yet (a non-nominal draw is refused)."""
    if trial is not None and (trial.contact_offset_m or any(trial.ft_drift_per_s)):
        raise ScenarioError("variation.enabled", "the spatial station has no trial variation yet")
    arm_cfg = config.arm
    builder = DiagramBuilder()
    physics = _add_spatial_physics(builder, config, attach_tool)
    plant, scene_graph, arm, tool_frame = (physics.plant, physics.scene_graph, physics.arm,
                                           physics.tool_frame)
    q0, X_WB, stiffness, chain = physics.q0, physics.X_WB, physics.stiffness, physics.chain
    contact_body, X_BC, X_WC_rest = physics.contact_body, physics.X_BC, physics.X_WC_rest
    model = physics.gravity_model

    period = arm_cfg.command_period_s
    min_move = _per_joint(trial.min_joint_move_rad if trial is not None
                          else arm_cfg.min_joint_move_rad)
    motor = builder.AddNamedSystem("arm_interface", ArmInterface(
        interface, q0, period, int(round(arm_cfg.command_latency_s / period)),
        _per_joint(arm_cfg.joint_velocity_limit_rad_per_s),
        _per_joint(arm_cfg.velocity_time_constant_s), min_move,
        arm_cfg.joint_acceleration_limit_rad_per_s2, arm_cfg.command_streaming_rate_hz,
        arm_cfg.command_buffer_size, arm_cfg.velocity_deadband_rad_per_s))
    builder.ExportInput(motor.get_input_port(), f"joint_{interface}_command")
    builder.ExportOutput(motor.GetOutputPort("joint_setpoint"), "joint_setpoint")
    builder.Connect(motor.GetOutputPort("desired_state"), plant.get_desired_state_input_port(arm))

    sensor_cfg = config.sensor
    sensor_joint = plant.GetJointByName(arm6.SENSOR_JOINT, arm)
    X_JcT = sensor_joint.frame_on_child().GetFixedPoseInBodyFrame().inverse() \
        @ tool_frame.GetFixedPoseInBodyFrame()
    sensors = add_sensors(builder, plant, arm, motor, arm_cfg.joint_sensor, StationSensors(
        q0, _per_joint(arm_cfg.encoder_resolution_rad()), period, int(sensor_joint.index()),
        X_JcT, _per_channel(sensor_cfg.resolution), sensor_cfg.sample_period_s,
        sensor_cfg.tare_time_s, np.zeros(6), calibration_error_matrix(
            _per_channel(sensor_cfg.accuracy_95_fraction), _per_channel(sensor_cfg.full_scale),
            sensor_cfg.calibration_seed), wrench_map=contact_wrench_map6(X_JcT)),
        6, sensor_cfg.sample_period_s)
    observer = builder.AddNamedSystem("observer", SpatialObserver(
        int(tool_frame.body().index()), tool_frame.GetFixedPoseInBodyFrame(),
        int(contact_body.index()), X_BC, X_WC_rest))
    builder.Connect(plant.get_body_poses_output_port(), observer.get_input_port())

    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "external_force")
    for name in ("joint_position_measured", "wrench_measured", "wrench_true"):
        builder.ExportOutput(sensors.GetOutputPort(name), name)
    for name in ("tool_pose", "beam_deflection"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("spatial_station")
    return SpatialStation(diagram, plant, config, Arm6Kinematics(), q0, stiffness, interface,
                          X_WB, contact_body, X_BC, config.spatial.workpiece, chain, model)


def make_station(config: StationConfig, **kwargs):
    """The station of ``config.kind``: ``MakeClampStation`` or ``MakeSpatialStation``."""
    if config.kind == "spatial":
        return MakeSpatialStation(config, **kwargs)
    from drake_clamp.station.station import MakeClampStation
    return MakeClampStation(config, **kwargs)

"""What the planar and the spatial station share, written once: the plant and scene-graph
skeleton, the devices (``add_devices``: the arm's interface, the sensors, the observer), the
exported ports, the bare plant, the initial state, the initialized context and the
read-outs.

The two stations (``station.MakeClampStation``, ``spatial_station.MakeSpatialStation``) are
siblings that differ only in the arm, the workpiece and the ports' sizes: each adds its
physics (``StationPhysics``: the plant with the arm seated on its workpiece, gravity
compensation, the workpiece's rest set-point, the servos' set-point left open) and says
how the planar figures of ``station.arm`` and ``station.sensor`` map onto its joints and
wrench channels (``DeviceFigures``); ``build_station`` does the rest.  ``station.kinds`` is
the table of the kinds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, ConstantVectorSource, RandomSource

from drake_clamp.scenario import StationConfig
from drake_clamp.station.devices import ArmInterface, StationSensors, calibration_error_matrix

# The station's kinematic read-outs for evaluation (the observer's outputs).
READOUT_PORTS = ("tool_pose", "beam_deflection")
# The sensors' outputs every station exports.
SENSOR_PORTS = ("joint_position_measured", "wrench_measured", "wrench_true", "wrench_saturated")


def add_plant(builder: DiagramBuilder, time_step_s: float):
    """The station's discrete MultibodyPlant (SAP) and SceneGraph in ``builder``."""
    return AddMultibodyPlant(
        MultibodyPlantConfig(time_step=time_step_s, discrete_contact_approximation="sap"),
        builder)


@dataclass
class StationPhysics:
    """A station's physics in a builder (what its sibling's ``_add_physics`` added): the
    finalized plant with the arm (``arm``, its tool-contact frame ``tool_frame``) seated at
    ``initial_joint_angles`` on the workpiece (the tool welded to the workpiece's contact
    frame ``X_BC`` on ``contact_body``, at rest ``X_WC_rest``), gravity compensation and the
    workpiece's rest set-point connected; the servos' set-point ``servo_setpoint`` ([q, v],
    an input port of 2 x joints) left open.  ``initial_joint_angles`` are the seat as the arm
    reports it; ``reported_joint_state`` (an output port: the arm's [q, v] as it reports
    them, the true angles less the drawn world's zero offsets; None: the plant's own) and
    ``sensor_mounting`` (the F/T sensor's channels against the tool's, m x m; None: aligned)
    are for the sensors."""

    plant: MultibodyPlant
    scene_graph: object
    arm: ModelInstanceIndex
    tool_frame: object
    kinematics: object
    initial_joint_angles: np.ndarray
    joint_stiffness_Nm_per_rad: np.ndarray
    servo_setpoint: object
    contact_body: object
    X_BC: RigidTransform
    X_WC_rest: RigidTransform
    reported_joint_state: object = None
    sensor_mounting: np.ndarray | None = None


def _offset_adder(builder: DiagramBuilder, offset: np.ndarray, name: str):
    """An ``Adder`` named ``name`` whose second input is the constant ``offset``."""
    adder = builder.AddNamedSystem(name, Adder(2, len(offset)))
    constant = builder.AddNamedSystem(f"{name}_value", ConstantVectorSource(offset))
    builder.Connect(constant.get_output_port(), adder.get_input_port(1))
    return adder


def with_offset(builder: DiagramBuilder, port, offset, name: str):
    """The output ``port`` plus the constant ``offset`` (an ``Adder`` named ``name``), or
    ``port`` itself where the offset is all zeros."""
    offset = np.asarray(offset, dtype=float)
    if not offset.any():
        return port
    adder = _offset_adder(builder, offset, name)
    builder.Connect(port, adder.get_input_port(0))
    return adder.get_output_port()


def offset_input(builder: DiagramBuilder, port, offset, name: str):
    """An input port whose value plus the constant ``offset`` feeds the input ``port`` (an
    ``Adder`` named ``name``), or ``port`` itself where the offset is all zeros."""
    offset = np.asarray(offset, dtype=float)
    if not offset.any():
        return port
    adder = _offset_adder(builder, offset, name)
    builder.Connect(adder.get_output_port(), port)
    return adder.get_input_port(0)


@dataclass
class DeviceFigures:
    """How a sibling takes the planar figures of ``station.arm`` and ``station.sensor``:
    ``per_joint`` maps a per-joint figure (three values, or one) onto its joints,
    ``per_channel`` a per-channel sensor figure ([F_z, F_x, T_y]) onto its wrench channels
    (``channels`` of them); ``min_joint_move_rad`` (its joints'), ``ft_drift_per_s`` (its
    channels'); ``wrench_map`` the sensor's (None: ``devices.contact_wrench_map``);
    ``observer(tool body, X_BT, contact body, X_BC, X_WC_rest)`` its read-outs' system."""

    per_joint: Callable
    per_channel: Callable
    channels: int
    min_joint_move_rad: object
    ft_drift_per_s: object
    observer: Callable[..., LeafSystem]
    wrench_map: object = None


def add_sensors(builder: DiagramBuilder, plant: MultibodyPlant, arm: ModelInstanceIndex, motor,
                joint_sensor: str, sensors: StationSensors, channels: int,
                sample_period_s: float, reported_joint_state=None) -> StationSensors:
    """Adds ``sensors`` (named ``sensors``) and its F/T white-noise source (``ft_noise``,
    ``channels`` Gaussians every ``sample_period_s``) to ``builder``, and feeds it the joint
    state (the link side as the arm reports it, ``reported_joint_state``, default the
    plant's own; or the servos' set-point for a motor-side sensor, ``joint_sensor``, which
    is in the arm's reported angles already) and the plant's reaction forces."""
    sensors = builder.AddNamedSystem("sensors", sensors)
    if joint_sensor == "link":
        sensed = plant.get_state_output_port(arm) if reported_joint_state is None \
            else reported_joint_state
    else:
        sensed = motor.GetOutputPort("desired_state")
    builder.Connect(sensed, sensors.GetInputPort("joint_state"))
    noise = builder.AddNamedSystem("ft_noise", RandomSource(
        RandomDistribution.kGaussian, channels, sample_period_s))
    builder.Connect(plant.get_reaction_forces_output_port(), sensors.GetInputPort("reaction_forces"))
    builder.Connect(noise.get_output_port(), sensors.GetInputPort("noise"))
    return sensors


@dataclass
class Devices:
    """What ``add_devices`` added: the arm's interface, the sensors and the observer."""

    arm_interface: ArmInterface
    sensors: StationSensors
    observer: LeafSystem


def add_devices(builder: DiagramBuilder, physics: StationPhysics, config: StationConfig,
                interface: str, figures: DeviceFigures, sensor_joint: str) -> Devices:
    """Adds the station's devices to ``builder`` and exports the command input and
    ``joint_setpoint``: the arm's interface (``arm_interface``, ``interface`` ``"position"``
    or ``"velocity"``) driving the servos' set-point, the sensors (``add_sensors``: the
    encoders and the F/T sensor mounted at joint ``sensor_joint``'s child frame) and the
    observer (``observer``, on the plant's body poses)."""
    plant, arm, tool_frame = physics.plant, physics.arm, physics.tool_frame
    q0 = physics.initial_joint_angles
    arm_cfg = config.arm
    per_joint, per_channel = figures.per_joint, figures.per_channel
    period = arm_cfg.command_period_s
    motor = builder.AddNamedSystem("arm_interface", ArmInterface(
        interface, q0, period, int(round(arm_cfg.command_latency_s / period)),
        per_joint(arm_cfg.joint_velocity_limit_rad_per_s),
        per_joint(arm_cfg.velocity_time_constant_s), figures.min_joint_move_rad,
        arm_cfg.joint_acceleration_limit_rad_per_s2, arm_cfg.command_streaming_rate_hz,
        arm_cfg.command_buffer_size, arm_cfg.velocity_deadband_rad_per_s))
    builder.ExportInput(motor.get_input_port(), f"joint_{interface}_command")
    builder.ExportOutput(motor.GetOutputPort("joint_setpoint"), "joint_setpoint")
    builder.Connect(motor.GetOutputPort("desired_state"), physics.servo_setpoint)

    sensor_cfg = config.sensor
    joint = plant.GetJointByName(sensor_joint, arm)
    X_JcT = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse() \
        @ tool_frame.GetFixedPoseInBodyFrame()
    wrench_map = None if figures.wrench_map is None else figures.wrench_map(X_JcT)
    sensors = add_sensors(builder, plant, arm, motor, arm_cfg.joint_sensor, StationSensors(
        q0, per_joint(arm_cfg.encoder_resolution_rad()), period, int(joint.index()), X_JcT,
        per_channel(sensor_cfg.resolution), sensor_cfg.sample_period_s, sensor_cfg.tare_time_s,
        figures.ft_drift_per_s, calibration_error_matrix(
            per_channel(sensor_cfg.accuracy_95_fraction), per_channel(sensor_cfg.full_scale),
            sensor_cfg.calibration_seed), wrench_map=wrench_map,
        full_scale=per_channel(sensor_cfg.full_scale), mounting=physics.sensor_mounting),
        figures.channels, sensor_cfg.sample_period_s, physics.reported_joint_state)
    observer = builder.AddNamedSystem("observer", figures.observer(
        int(tool_frame.body().index()), tool_frame.GetFixedPoseInBodyFrame(),
        int(physics.contact_body.index()), physics.X_BC, physics.X_WC_rest))
    builder.Connect(plant.get_body_poses_output_port(), observer.get_input_port())
    return Devices(motor, sensors, observer)


def export_ports(builder: DiagramBuilder, physics: StationPhysics, devices: Devices,
                 body_poses: bool = False) -> None:
    """Exports the station's ports (after ``add_devices``'s): ``external_force``; the
    sensors' ``SENSOR_PORTS``, the observer's ``READOUT_PORTS``; ``plant_state``, the
    plant's ``reaction_forces`` (what its F/T sensor measures, for ``sim-driver``), its
    ``body_poses`` where asked, ``query_object``."""
    plant = physics.plant
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "external_force")
    for name in SENSOR_PORTS:
        builder.ExportOutput(devices.sensors.GetOutputPort(name), name)
    for name in READOUT_PORTS:
        builder.ExportOutput(devices.observer.GetOutputPort(name), name)
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(plant.get_reaction_forces_output_port(), "reaction_forces")
    if body_poses:
        builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(physics.scene_graph.get_query_output_port(), "query_object")


def add_visualizer(builder: DiagramBuilder, physics: StationPhysics, meshcat: Meshcat) -> None:
    """Meshcat's illustration of the station's scene."""
    MeshcatVisualizer.AddToBuilder(builder, physics.scene_graph, meshcat,
                                   MeshcatVisualizerParams(role=Role.kIllustration))


@dataclass
class BarePlant:
    """The station's physics alone (no arm interface, no sensors): a reference for the cost
    of the simulation.  ``diagram`` has the input ``desired_state`` = the servos' set-point
    [q, v] (rad, rad/s) and the output ``plant_state``.

    .. pydrake_system::

        name: bare_plant
        input_ports:
        - desired_state
        output_ports:
        - plant_state
    """

    diagram: Diagram
    plant: MultibodyPlant
    kinematics: object
    initial_joint_angles: np.ndarray
    station_class: type  # the station it is the physics of (``along_tool``)
    gravity_model: MultibodyPlant | None = None  # the spatial one's: InverseDynamics refers to it

    def along_tool(self, distance_m: float) -> np.ndarray:
        """Its station's ``along_tool``."""
        return self.station_class.along_tool(distance_m)


def make_bare_plant(physics: StationPhysics, builder: DiagramBuilder, name: str,
                    station_class: type, gravity_model: MultibodyPlant | None = None) -> BarePlant:
    """The ``BarePlant`` of ``physics`` (added to ``builder``, tool attached) of a
    ``station_class`` station: the servos' set-point exported as ``desired_state``, the
    plant's state as ``plant_state``."""
    builder.ExportInput(physics.servo_setpoint, "desired_state")
    builder.ExportOutput(physics.plant.get_state_output_port(), "plant_state")
    diagram = builder.Build()
    diagram.set_name(name)
    return BarePlant(diagram, physics.plant, physics.kinematics, physics.initial_joint_angles,
                     station_class, gravity_model)


@dataclass
class StationBase:
    """A built station (``MakeClampStation``'s ``ClampStation``, ``MakeSpatialStation``'s
    ``SpatialStation``): its Diagram and the handles needed to set it up and read it.
    ``JOINTS`` and ``WRENCH_CHANNELS`` size its ports; ``NORMAL_AXIS`` is F_z's channel."""

    JOINTS: ClassVar[int]
    WRENCH_CHANNELS: ClassVar[int]
    NORMAL_AXIS: ClassVar[int]

    diagram: Diagram
    plant: MultibodyPlant
    config: StationConfig
    kinematics: object
    initial_joint_angles: np.ndarray
    joint_stiffness_Nm_per_rad: np.ndarray
    interface: str

    @staticmethod
    def along_tool(distance_m: float) -> np.ndarray:
        """The tool-contact frame's motion ``distance_m`` along the tool's axis, in the rows
        of ``kinematics.jacobian`` (each sibling's own)."""
        raise NotImplementedError

    def set_initial_state(self, root_context: Context, seed: int | None = None) -> None:
        """Every subsystem at its construction default (arm at the initial pose, servo and
        command delay holding it, workpiece unloaded, sensor zeroed) and the sensor noise
        seeded (``seed``, default the scenario's ``sensor.seed``), by ``SetRandomContext``.

        ``root_context`` is the context of the station's diagram or of any diagram that
        contains it."""
        context = self.diagram.GetMyMutableContextFromRoot(root_context)
        self.diagram.SetRandomContext(
            context, RandomGenerator(self.config.sensor.seed if seed is None else seed))

    def create_initialized_context(self, seed: int | None = None) -> Context:
        """A fresh context of the station alone, in the initial state."""
        context = self.diagram.CreateDefaultContext()
        self.set_initial_state(context, seed)
        return context

    def readouts(self, plant_positions: np.ndarray) -> dict[str, np.ndarray]:
        """``READOUT_PORTS`` (``tool_pose``, ``beam_deflection``) at each row of
        ``plant_positions`` (the plant's generalized positions, rad and m), (n, the port's
        size) each: the observer's outputs evaluated on a scratch context, after a run."""
        context = self.diagram.CreateDefaultContext()
        plant_context = self.diagram.GetMutableSubsystemContext(self.plant, context)
        ports = [self.diagram.GetOutputPort(name) for name in READOUT_PORTS]
        values = {name: np.empty((len(plant_positions), port.size()))
                  for name, port in zip(READOUT_PORTS, ports)}
        for k, q in enumerate(plant_positions):
            self.plant.SetPositions(plant_context, q)
            for name, port in zip(READOUT_PORTS, ports):
                values[name][k] = port.Eval(context)
        return values

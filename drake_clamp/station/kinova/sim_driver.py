"""The simulated station behind the Kinova LCM protocol (``drake-clamp sim-driver``): what a
user without an arm, and the tests, run in place of the robot's driver.

``MakeSimDriver(scenario, lcm)`` builds the station (``MakeClampStation`` on the velocity
interface, the trial of ``scenario.variation`` drawn with ``sensor.seed``, as
``run_interaction`` draws it) with, on the bus of ``lcm``:

* ``robot.command_channel``: ``lcmt_jaco_command`` in (``JacoCommandReader``): the station's
  joints' velocities (``robot.station_joints``, ``robot.joint_signs``) into the station's
  ``joint_velocity_command``; the other joints and the fingers are not simulated.  As the
  arm's velocity streaming does, a command stream that stops (no new ``utime`` for longer
  than ``robot.stream_timeout_s``) stops the joints (zero velocity) until it resumes.
* ``robot.status_channel``: ``lcmt_jaco_status`` out every command period: the station's
  ``joint_position_measured`` mapped to the arm's joints (``messages.robot_angles``;
  the joints the station does not simulate report 0), their velocities from the plant.
* ``robot.ft_channel``: ``lcmt_force_torque`` out every sensor period, what the plant's
  own sensor measures (``ForceTorqueWriter``): the reaction at the sensor's weld
  (``arm.SENSOR_JOINT``) turned into ATI's convention, the load the tool applies to the
  sensor at the sensor frame S, in S, the tool's weight (the plant's tool, 40 g) in it;
  S is placed on the plant's tool by the mounting the scenario gives
  (``robot.contact_position_m``, ``robot.sensor_to_contact_rpy_rad``), and a constant
  offset ``FT_BIAS`` is added.  The station's sensor errors (noise, calibration error,
  drift, and the drawn world's mounting turn, ``station.world``: its ``wrench_measured``
  less its ``wrench_true``) are added as a load at the
  contact, so that a run against the driver sees the station's noise.  Nothing here uses
  the bridge's conversion (``messages.contact_wrench``), so a sign, frame or weight error
  on either side shows.

``run_sim_driver`` runs it at the wall clock's pace (Simulator target real-time rate 1), from
the first command on (see there why).
"""

from __future__ import annotations

import time

import numpy as np
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from drake_clamp.scenario import RobotConfig, Scenario
from drake_clamp.station.arm import ARM_JOINTS, SENSOR_JOINT, TOOL_FRAME
from drake_clamp.station.kinova.messages import robot_angles, robot_velocities, station_velocities
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.variation import draw_trial

# A Mini45's unloaded offset after power-up is of the order of 1% of its range; these are
# our choice (N, N, N, N m, N m, N m), removed by the interface's tare.
FT_BIAS = np.array([0.8, -0.5, 1.5, 0.010, -0.020, 0.005])


class JacoCommandReader(LeafSystem):
    """Input ``command`` (``lcmt_jaco_command``); state output ``joint_velocity_command``
    (the station's 3, rad/s), every ``period_s``; zero before the first command and while
    no new one has come for longer than ``timeout_s`` (of simulated time: the driver's clock
    is the wall clock).

    .. pydrake_system::

        name: JacoCommandReader
        input_ports:
        - command
        output_ports:
        - joint_velocity_command
    """

    def __init__(self, robot: RobotConfig, period_s: float, timeout_s: float):
        super().__init__()
        self._robot = robot
        self._timeout = float(timeout_s)
        self._command = self.DeclareAbstractInputPort("command", AbstractValue.Make(lcmt_jaco_command()))
        self._v = self.DeclareDiscreteState(3)
        self._seen = self.DeclareDiscreteState(np.array([-1.0, 0.0]))  # [utime, at time s]
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_velocity_command", self._v)

    def _update(self, context, discrete_state):
        msg = self._command.Eval(context)
        seen = discrete_state.get_mutable_value(self._seen)
        t = context.get_time()
        if msg.num_joints >= self._robot.num_joints and msg.utime != seen[0]:
            seen[0], seen[1] = msg.utime, t
            discrete_state.set_value(self._v, station_velocities(msg.joint_velocity, self._robot))
        elif seen[0] < 0 or t - seen[1] > self._timeout + 1e-9:
            discrete_state.set_value(self._v, np.zeros(3))


class JacoStatusWriter(LeafSystem):
    """Inputs ``joint_position_measured`` (rad) and ``plant_state``; output ``status``
    (``lcmt_jaco_status``, the arm's joints, the station's mapped; velocities from the
    plant; torques and currents 0).

    .. pydrake_system::

        name: JacoStatusWriter
        input_ports:
        - joint_position_measured
        - plant_state
        output_ports:
        - status
    """

    def __init__(self, robot: RobotConfig, state_size: int, velocity_index):
        super().__init__()
        self._robot = robot
        self._velocity_index = list(velocity_index)
        self._q = self.DeclareVectorInputPort("joint_position_measured", 3)
        self._state = self.DeclareVectorInputPort("plant_state", state_size)
        self.DeclareAbstractOutputPort("status", lambda: AbstractValue.Make(lcmt_jaco_status()),
                                       self._calc)

    def _calc(self, context, output):
        robot = self._robot
        n, f = robot.num_joints, robot.num_fingers
        msg = lcmt_jaco_status()
        msg.utime = int(round(1e6 * context.get_time()))
        msg.num_joints = n
        msg.joint_position = robot_angles(self._q.Eval(context), robot).tolist()
        state = self._state.Eval(context)
        msg.joint_velocity = robot_velocities(state[self._velocity_index], robot).tolist()
        msg.joint_torque = msg.joint_torque_external = msg.joint_current = [0.0] * n
        msg.num_fingers = f
        msg.finger_position = msg.finger_velocity = msg.finger_torque = [0.0] * f
        msg.finger_torque_external = msg.finger_current = [0.0] * f
        output.set_value(msg)


class ForceTorqueWriter(LeafSystem):
    """Inputs ``reaction_forces`` (the station plant's), ``wrench_measured`` and
    ``wrench_true`` ([F_z, F_x, T_y], the station's); sampled every ``period_s`` (as the
    station's sensor samples: the same instant of the plant's steps, whose reaction
    ripples from one step to the next while the arm moves) into the state output ``ft``
    (``lcmt_force_torque``, stamped with the sample's time): the raw reading [f; tau] of a
    sensor at frame S, in ATI's convention (the load the tool applies to the sensor, at
    S's origin, in S).

    The plant's reaction at the sensor joint (``joint_index``) is the force of the sensor
    body on the tool at the joint's child frame Jc, in Jc; the reading is minus it, shifted
    to S (``X_JcS``) and expressed in S.  Added: the station's sensor error e =
    ``wrench_measured`` - ``wrench_true`` as a change of the contact load (the tool pushing
    e more at the contact frame T, ``X_ST``: T in S), and ``bias`` (6).

    .. pydrake_system::

        name: ForceTorqueWriter
        input_ports:
        - reaction_forces
        - wrench_measured
        - wrench_true
        output_ports:
        - ft
    """

    def __init__(self, joint_index: int, X_JcS: RigidTransform, X_ST: RigidTransform, bias,
                 period_s: float):
        super().__init__()
        self._joint = int(joint_index)
        self._X_SJc = X_JcS.inverse()
        self._X_ST = X_ST
        self._bias = np.asarray(bias, dtype=float)
        self._reactions = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._measured = self.DeclareVectorInputPort("wrench_measured", 3)
        self._true = self.DeclareVectorInputPort("wrench_true", 3)
        self._sample = self.DeclareDiscreteState(7)  # [reading (6), its time (s)]
        self.DeclareInitializationDiscreteUpdateEvent(self._update)  # the reading at rest
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareAbstractOutputPort("ft", lambda: AbstractValue.Make(lcmt_force_torque()),
                                       self._calc, prerequisites_of_calc={self.xd_ticket()})

    @staticmethod
    def _at(F_B: SpatialForce, X_AB: RigidTransform) -> SpatialForce:
        """A spatial force at B's origin, in B, moved to A's origin and expressed in A."""
        return F_B.Rotate(X_AB.rotation()).Shift(-X_AB.translation())

    def _update(self, context, discrete_state):
        F_Jc = self._reactions.Eval(context)[self._joint]  # the sensor body on the tool
        on_sensor = self._at(F_Jc, self._X_SJc)
        F_z, F_x, T_y = self._measured.Eval(context) - self._true.Eval(context)
        pushing = self._at(SpatialForce(tau=[0.0, T_y, 0.0], f=[F_x, 0.0, F_z]), self._X_ST)
        # The tool pushing e more loads the sensor by -e (the tool's statics).
        r = -np.r_[on_sensor.translational() + pushing.translational(),
                   on_sensor.rotational() + pushing.rotational()] + self._bias
        discrete_state.set_value(self._sample, np.r_[r, context.get_time()])

    def _calc(self, context, output):
        sample = context.get_discrete_state(self._sample).get_value()
        msg = lcmt_force_torque()
        msg.timestamp = int(round(1e6 * sample[6]))
        msg.fx, msg.fy, msg.fz, msg.tx, msg.ty, msg.tz = (float(x) for x in sample[:6])
        output.set_value(msg)


def sensor_mounting(plant, robot: RobotConfig) -> tuple[RigidTransform, RigidTransform]:
    """(X_JcS, X_ST): the sensor frame S on the plant's tool, placed so that the plant's
    tool-contact frame T is where ``robot`` says it is in S (``contact_position_m``,
    ``sensor_to_contact_rpy_rad``), and T in S."""
    joint = plant.GetJointByName(SENSOR_JOINT)
    X_JcT = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse() \
        @ plant.GetFrameByName(TOOL_FRAME).GetFixedPoseInBodyFrame()
    X_ST = RigidTransform(RollPitchYaw(robot.sensor_to_contact_rpy_rad),
                          np.asarray(robot.contact_position_m, dtype=float))
    return X_JcT @ X_ST.inverse(), X_ST


def MakeSimDriver(scenario: Scenario, lcm):
    """The station and its LCM driver in one Diagram; returns (diagram, station)."""
    robot, config = scenario.robot, scenario.station
    trial = draw_trial(scenario.variation, config, config.sensor.seed)
    builder = DiagramBuilder()
    station = MakeClampStation(config, interface="velocity", trial=trial)
    builder.AddNamedSystem("station", station.diagram)
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    period = config.arm.command_period_s
    sub = builder.AddNamedSystem("command_subscriber", LcmSubscriberSystem.Make(
        robot.command_channel, lcmt_jaco_command, bus))
    reader = builder.AddNamedSystem("command_reader", JacoCommandReader(
        robot, period, robot.stream_timeout_s))
    builder.Connect(sub.get_output_port(), reader.get_input_port())
    builder.Connect(reader.get_output_port(), station.diagram.GetInputPort("joint_velocity_command"))
    plant = station.plant
    velocity_index = [plant.num_positions() + plant.GetJointByName(name).velocity_start()
                      for name in ARM_JOINTS]
    status = builder.AddNamedSystem("status_writer", JacoStatusWriter(
        robot, plant.num_multibody_states(), velocity_index))
    X_JcS, X_ST = sensor_mounting(plant, robot)
    ft = builder.AddNamedSystem("ft_writer", ForceTorqueWriter(
        plant.GetJointByName(SENSOR_JOINT).index(), X_JcS, X_ST, FT_BIAS,
        config.sensor.sample_period_s))
    for name in ("joint_position_measured", "plant_state"):
        builder.Connect(station.diagram.GetOutputPort(name), status.GetInputPort(name))
    for name in ("reaction_forces", "wrench_measured", "wrench_true"):
        builder.Connect(station.diagram.GetOutputPort(name), ft.GetInputPort(name))
    for name, port, channel, kind, rate in (
            ("status_publisher", status.get_output_port(), robot.status_channel, lcmt_jaco_status, period),
            ("ft_publisher", ft.get_output_port(), robot.ft_channel, lcmt_force_torque,
             config.sensor.sample_period_s)):
        publisher = builder.AddNamedSystem(name, LcmPublisherSystem.Make(
            channel, kind, bus, publish_period=rate))
        builder.Connect(port, publisher.get_input_port())
    diagram = builder.Build()
    diagram.set_name("sim_driver")
    return diagram, station


def _wait_for_commands(diagram, context, lcm, robot: RobotConfig, period_s: float,
                       deadline: float | None) -> bool:
    """Publishes the initial status and F/T (at rest, stamped by the wall clock) every
    ``period_s`` until a command arrives (True) or the wall clock passes ``deadline``."""
    arrived = []
    lcm.Subscribe(robot.command_channel, lambda data: arrived.append(True) if not arrived else None)
    ports = [(diagram.GetSubsystemByName(name).get_output_port(), channel) for name, channel in (
        ("status_writer", robot.status_channel), ("ft_writer", robot.ft_channel))]
    while not arrived and (deadline is None or time.monotonic() < deadline):
        stamp = int(time.time() * 1e6)
        for port, channel in ports:
            msg = port.Eval(port.get_system().GetMyContextFromRoot(context))
            if hasattr(msg, "utime"):
                msg.utime = stamp
            else:
                msg.timestamp = stamp
            lcm.Publish(channel, msg.encode())
        lcm.HandleSubscriptions(int(1e3 * period_s))
    return bool(arrived)


def run_sim_driver(scenario: Scenario, lcm, duration_s: float | None = None,
                   progress=lambda line: None, chunk_s: float = 1.0) -> dict:
    """Runs the driver in real time: it publishes the station's initial state until the first
    command arrives, then simulates ``duration_s`` from there (None: until interrupted);
    a driver that gets no command within ``duration_s`` (wall clock) ends without
    simulating.  Returns ``duration_s`` (simulated) and ``realtime_rate`` (achieved).

    Why the clock starts at the first command: so that a run against the driver starts,
    as an in-process run does, from the station's initial state, the sensor's tare at
    ``sensor.tare_time_s`` included; a loopback then reproduces the in-process run
    (the arm at rest meanwhile, as a real arm waits for its driver's first command)."""
    diagram, station = MakeSimDriver(scenario, lcm)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_state(context)
    simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    progress("sim-driver: publishing; waiting for the first command")
    t = 0.0
    start = time.perf_counter()
    try:
        deadline = None if duration_s is None else time.monotonic() + duration_s
        if _wait_for_commands(diagram, context, lcm, scenario.robot,
                              scenario.station.arm.command_period_s, deadline):
            progress("sim-driver: commanded; simulating")
            simulator.ResetStatistics()  # real time counts from here, not from Initialize
            start = time.perf_counter()
            while duration_s is None or t < duration_s - 1e-9:
                t = t + chunk_s if duration_s is None else min(t + chunk_s, duration_s)
                simulator.AdvanceTo(t)
    except KeyboardInterrupt:
        progress("sim-driver: interrupted")
    t = simulator.get_context().get_time()
    wall = time.perf_counter() - start
    return {"duration_s": t, "realtime_rate": t / wall if wall > 0 and t > 0 else 0.0}

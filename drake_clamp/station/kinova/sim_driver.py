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
* ``robot.ft_channel``: ``lcmt_force_torque`` out every sensor period: the station's
  ``wrench_measured`` (noise, calibration error, its tare) as a raw sensor would read it
  (``messages.sensor_reading``): the tool's weight at the measured pose and a constant
  offset ``FT_BIAS`` added, in the sensor frame, so that the interface's weight
  compensation and tare do the work they do on a real sensor.

``run_sim_driver`` runs it at the wall clock's pace (Simulator target real-time rate 1), from
the first command on (see there why).
"""

from __future__ import annotations

import time

import numpy as np
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from drake_clamp.scenario import RobotConfig, Scenario
from drake_clamp.station.arm import ARM_JOINTS, ArmKinematics
from drake_clamp.station.kinova.messages import (contact_rotation, robot_angles, robot_velocities,
                                                 sensor_reading, station_velocities)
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
    """Inputs ``wrench_measured`` ([F_z, F_x, T_y]) and ``joint_position_measured``;
    output ``ft`` (``lcmt_force_torque``: ``sensor_reading`` with ``FT_BIAS``).

    .. pydrake_system::

        name: ForceTorqueWriter
        input_ports:
        - wrench_measured
        - joint_position_measured
        output_ports:
        - ft
    """

    def __init__(self, robot: RobotConfig, kinematics: ArmKinematics):
        super().__init__()
        self._robot = robot
        self._kinematics = kinematics
        self._w = self.DeclareVectorInputPort("wrench_measured", 3)
        self._q = self.DeclareVectorInputPort("joint_position_measured", 3)
        self.DeclareAbstractOutputPort("ft", lambda: AbstractValue.Make(lcmt_force_torque()),
                                       self._calc)

    def _calc(self, context, output):
        R_WT = contact_rotation(self._kinematics, self._q.Eval(context))
        r = sensor_reading(self._w.Eval(context), R_WT, self._robot, FT_BIAS)
        msg = lcmt_force_torque()
        msg.timestamp = int(round(1e6 * context.get_time()))
        msg.fx, msg.fy, msg.fz, msg.tx, msg.ty, msg.tz = (float(x) for x in r)
        output.set_value(msg)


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
    ft = builder.AddNamedSystem("ft_writer", ForceTorqueWriter(robot, ArmKinematics()))
    for name in ("joint_position_measured",):
        builder.Connect(station.diagram.GetOutputPort(name), status.GetInputPort(name))
        builder.Connect(station.diagram.GetOutputPort(name), ft.GetInputPort(name))
    builder.Connect(station.diagram.GetOutputPort("plant_state"), status.GetInputPort("plant_state"))
    builder.Connect(station.diagram.GetOutputPort("wrench_measured"), ft.GetInputPort("wrench_measured"))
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

"""The station's twin on a real arm, its factory: the same ports, over Drake's Kinova LCM
protocol.

``MakeClampStationInterface(config, lcm, robot)`` returns a ``ClampStationInterface`` whose
``diagram`` has the ports of ``MakeClampStation``'s that a controller uses:

input
  ``joint_position_command``   3 joint angles (rad), or, with ``interface="velocity"``,
  ``joint_velocity_command``   3 joint velocities (rad/s)
output
  ``joint_position_measured``  the station's 3 joints (rad), from ``lcmt_jaco_status``
  ``wrench_measured``          [F_z, F_x, T_y] in the tool-contact frame (N, N, N m), from
                               ``lcmt_force_torque``, the tool's weight removed and tared
  ``joint_setpoint``           (position interface) the set-point after the minimum move

What a simulated run adds for evaluation (``wrench_true``, ``plant_state``, the read-outs)
does not exist on a robot; ``experiments.runner`` logs what the station has and leaves
the rest NaN.

**Commands.**  Every period one ``lcmt_jaco_command`` on ``robot.command_channel``: joint
velocities for all ``robot.num_joints`` joints (the station's three at
``robot.station_joints``, zero for the others, which so hold the angles they had) and zero
finger velocities; ``joint_position`` carries the arm's last reported angles (the Kinova
driver streams velocities).  The position interface is streamed as velocities
(``PositionStreamer``): the interface runs the position interface's own trajectory
generator (``devices.rate_limit_step``: the arm's velocity and acceleration limits,
synchronized joints) after its minimum-move deadband (``devices.deadband_step``,
``station.arm.min_joint_move_rad``; set it to 0 for none) on its own set-point and sends the
generator's velocity, feed-forward.  The deadband is the position interface's, not a
second one on top of the arm's: appendix B measured it for commanded moves, the station
models it on the position interface only, and the arm, sent velocities, never sees a
position to apply its own to (docs/hardware.md).  Not a servo loop v = k (q_cmd - q_measured): the
Gen2's angle sensors are on the actuators' outputs, past the joints' compliance, and a loop
closed on them would push through the compliance that the controllers were written (and
tuned) against, stiffening the arm and changing the force each increment makes.  The
arm's motor integrates the streamed velocity as the position interface's trajectory would
move it, so the controllers see the interface the station simulates.

**Status.**  ``lcmt_jaco_status`` -> the station's angles, theta_i = s_i q_(j_i) + o_i
(``robot.joint_signs``, ``robot.station_joints``, ``robot.joint_offsets_rad``).

**Wrench.**  ``lcmt_force_torque`` is read in ATI's convention, the load the tool applies
to the sensor at the sensor frame S (see ``RobotConfig``).  ``contact_wrench`` removes the
tool's weight, m g_S at its centre of mass c (g_S: gravity in S at the measured pose, from
the arm's kinematics), shifts the rest to the contact point p and expresses it in the
tool-contact frame: [F_z, F_x, T_y] of the force and moment the tool applies to the
workpiece, as the station reports it.  Like the station's sensor, the result is tared on
its own reading until ``sensor.tare_time_s`` (the sensor's offset, and any preload at the
seat, removed).  After the tare a load out of the arm's plane over the mounting check's bound
(``ForceTorqueReader``, ``robot.out_of_plane_fraction``) stops the run: ``finish`` then
raises ``SensorMountingError`` (exit 2) naming ``robot.sensor_to_contact_rpy_rad``.

**Timing and safety.**  The diagram runs at the wall clock's pace (``realtime_rate`` 1);
``LcmInterfaceSystem`` hands the received messages to the subscribers at every step.  Each
stream has a watchdog (``watchdog.StreamWatch``, checked every period by the wall clock): a
message more than ``robot.late_message_s`` after the one before is late (counted; the run
rides through it, holding the last command); no new message for longer than
``robot.stream_timeout_s`` is a lost stream, and ends the run there (``StreamStopped``,
``stopped_on_stream_loss``).  ``stream_report`` gives the run's JSON its
``late_messages``, ``longest_gap_s`` and ``stopped_on_stream_loss``.  After any end of a
run (done, safety stop, stream loss, Ctrl-C) ``finish`` commands zero velocity.  Before
anything is built the factory waits up to ``robot.connect_timeout_s`` for both streams and
refuses a first pose more than ``robot.start_tolerance_rad`` from the seat
(``StartPoseError``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from drake_clamp.errors import UserError
from drake_clamp.scenario import RobotConfig, StationConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.kinova.messages import robot_angles, station_angles, zero_command
from drake_clamp.station.kinova.systems import (ForceTorqueReader, JacoCommandWriter,
                                                JacoStatusReader, PositionStreamer)
from drake_clamp.station.kinova.watchdog import CTRL_C, LATE, LONGEST, StreamStopped
from drake_clamp.station.station import ClampStation, arm_joint_stiffness, initial_joint_angles

ZERO_COMMANDS = 3  # zero-velocity commands sent at the end of a run, one a period


class StartPoseError(UserError):
    """The arm is not where a run may start: refused before anything moves (exit 2)."""


class SensorMountingError(UserError):
    """The F/T sensor's mounting in ``robot`` is not the arm's (the mounting check,
    ``ForceTorqueReader``): the run stopped at its first loaded increment (exit 2)."""


@dataclass
class ClampStationInterface:
    """The built interface: its Diagram and what a controller and the runner read of a
    ``ClampStation`` (``config``, ``kinematics``, ``initial_joint_angles`` = the seat at
    ``config.tool_location_m``, ``joint_stiffness_Nm_per_rad`` = the model's, for
    ``nominal_joint_stiffness``), the arm's first reported pose (``start_joint_angles``), and
    the run's hooks (``realtime_rate``, ``finish``)."""

    diagram: Diagram
    config: StationConfig
    robot: RobotConfig
    kinematics: ArmKinematics
    initial_joint_angles: np.ndarray
    start_joint_angles: np.ndarray
    joint_stiffness_Nm_per_rad: np.ndarray
    interface: str
    lcm: object
    status_reader: JacoStatusReader
    ft_reader: ForceTorqueReader
    plant = None  # no plant state on a robot
    realtime_rate = 1.0  # paced by the wall clock
    nominal_joint_stiffness = ClampStation.nominal_joint_stiffness

    def set_initial_state(self, root_context, seed=None) -> None:
        """Nothing to seed on a robot (the signature of ``ClampStation``'s)."""

    def readouts(self, plant_positions) -> dict[str, np.ndarray]:
        """No plant on a robot: the read-outs are NaN."""
        n = len(plant_positions)
        return {"tool_pose": np.full((n, 3), np.nan), "beam_deflection": np.full((n, 3), np.nan)}

    def stream_stop(self, root_context) -> str | None:
        """What stopped the run (``"the status stream (CHANNEL) was lost: ..."``), or None."""
        for reader in (self.status_reader, self.ft_reader):
            what = reader.stopped(reader.GetMyContextFromRoot(root_context))
            if what:
                return what
        return None

    def stream_report(self, root_context) -> dict:
        """The run's JSON keys of the two streams' watchdogs: ``late_messages`` (both
        streams' late messages), ``longest_gap_s`` (s, the longest gap between messages on
        either, by the wall clock) and ``stopped_on_stream_loss``."""
        watches = [reader.watch(reader.GetMyContextFromRoot(root_context))
                   for reader in (self.status_reader, self.ft_reader)]
        return {"late_messages": int(sum(w[LATE] for w in watches)),
                "longest_gap_s": float(max(w[LONGEST] for w in watches)),
                "stopped_on_stream_loss": self.stream_stop(root_context) is not None}

    def command_zero(self) -> None:
        """Publishes ``ZERO_COMMANDS`` zero-velocity commands, one a period."""
        period = self.config.arm.command_period_s
        for k in range(ZERO_COMMANDS):
            msg = zero_command(self.robot, int(time.time() * 1e6),
                               robot_angles(self.start_joint_angles, self.robot))
            self.lcm.Publish(self.robot.command_channel, msg.encode())
            if k + 1 < ZERO_COMMANDS:
                time.sleep(period)

    def finish(self, root_context, failed: bool = False) -> None:
        """After a run (however it ended): command zero velocity; then raise
        KeyboardInterrupt if Ctrl-C ended it (``CTRL_C``), and, unless the run is already
        failing (``failed``: an exception), ``StreamStopped`` if a stream was lost (its
        ``summary``: the run's JSON then)."""
        try:
            self.command_zero()
        finally:
            CTRL_C.restore()
        if CTRL_C.pressed.is_set():
            raise KeyboardInterrupt
        if failed:
            return
        mounting = self.ft_reader.mounting_error(self.ft_reader.GetMyContextFromRoot(root_context))
        if mounting:
            raise SensorMountingError(f"{mounting}; commanded zero velocity and stopped the run")
        stopped = self.stream_stop(root_context)
        if stopped:
            error = StreamStopped(f"{stopped}; commanded zero velocity and stopped the run")
            error.summary = {"succeeded": False, "failure_reason": str(error),
                             **self.stream_report(root_context), "robot": "lcm",
                             "lcm_url": self.lcm.get_lcm_url()}
            raise error


def wait_for_streams(lcm, robot: RobotConfig) -> tuple[lcmt_jaco_status, lcmt_force_torque]:
    """The first status and F/T messages on the bus, waited for up to
    ``robot.connect_timeout_s``; ``StreamStopped`` naming what did not come."""
    got = {}

    def keep(key, kind):  # the first message only (Python subscriptions cannot be undone)
        return lambda data: None if key in got else got.setdefault(key, kind.decode(data))

    lcm.Subscribe(robot.status_channel, keep("status", lcmt_jaco_status))
    lcm.Subscribe(robot.ft_channel, keep("ft", lcmt_force_torque))
    deadline = time.monotonic() + robot.connect_timeout_s
    while len(got) < 2 and time.monotonic() < deadline:
        lcm.HandleSubscriptions(10)
    missing = [f"the {what} stream ({channel})" for what, key, channel in (
        ("status", "status", robot.status_channel), ("F/T", "ft", robot.ft_channel)) if key not in got]
    if missing:
        raise StreamStopped(f"{' and '.join(missing)} sent nothing within "
                            f"{robot.connect_timeout_s:g} s at {lcm.get_lcm_url()}; is the "
                            "driver running (drake-clamp sim-driver --lcm-url URL)?")
    status = got["status"]
    if status.num_joints < robot.num_joints:
        raise StartPoseError(f"the status on {robot.status_channel} has {status.num_joints} "
                             f"joints; scenario field 'robot.num_joints' says {robot.num_joints}")
    return status, got["ft"]


def check_start_pose(theta_start, theta_seat, robot: RobotConfig) -> None:
    """``StartPoseError`` if any station joint is more than ``robot.start_tolerance_rad``
    from the seat."""
    error = np.asarray(theta_start) - np.asarray(theta_seat)
    worst = int(np.argmax(np.abs(error)))
    if abs(error[worst]) > robot.start_tolerance_rad:
        joint = robot.station_joints[worst]
        raise StartPoseError(
            f"the arm's start pose is {abs(error[worst]):.4f} rad from the seated pose at joint "
            f"{joint} (station joint {worst + 1}: reads {theta_start[worst]:.4f}, seat "
            f"{theta_seat[worst]:.4f} rad), more than scenario field 'robot.start_tolerance_rad' "
            f"= {robot.start_tolerance_rad:g} rad; seat the tool on the guide at "
            "station.tool_location_m (or check robot.joint_signs and robot.joint_offsets_rad) "
            "before starting: nothing was commanded")


def MakeClampStationInterface(config: StationConfig, lcm, robot: RobotConfig | None = None,
                              interface: str = "position") -> ClampStationInterface:
    """Connects to the arm on ``lcm`` (a ``pydrake.lcm.DrakeLcm``) and builds the interface
    (see the module's docstring).  Waits for both streams and checks the start pose first:
    ``StreamStopped`` or ``StartPoseError``, and nothing is commanded.

    .. pydrake_system::

        name: clamp_station_interface
        input_ports:
        - joint_position_command (or joint_velocity_command)
        output_ports:
        - joint_setpoint (position interface only)
        - joint_position_measured
        - wrench_measured
    """
    robot = robot or RobotConfig()
    if interface not in ("position", "velocity"):
        raise ValueError(f"interface must be 'position' or 'velocity' (got {interface!r})")
    kinematics = ArmKinematics()
    seat = initial_joint_angles(kinematics, config, config.tool_location_m, "station.tool_location_m")
    status, _ = wait_for_streams(lcm, robot)
    start = station_angles(status.joint_position, robot)
    check_start_pose(start, seat, robot)

    arm = config.arm
    period = arm.command_period_s
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    status_sub = builder.AddNamedSystem("status_subscriber", LcmSubscriberSystem.Make(
        robot.status_channel, lcmt_jaco_status, bus))
    ft_sub = builder.AddNamedSystem("ft_subscriber", LcmSubscriberSystem.Make(
        robot.ft_channel, lcmt_force_torque, bus))
    reader = builder.AddNamedSystem("status_reader", JacoStatusReader(robot, start, period))
    ft = builder.AddNamedSystem("ft_reader", ForceTorqueReader(
        robot, kinematics, config.sensor.sample_period_s, config.sensor.tare_time_s))
    writer = builder.AddNamedSystem("command_writer", JacoCommandWriter(robot, period))
    publisher = builder.AddNamedSystem("command_publisher", LcmPublisherSystem.Make(
        robot.command_channel, lcmt_jaco_command, bus, publish_period=period))
    builder.Connect(status_sub.get_output_port(), reader.GetInputPort("status"))
    builder.Connect(ft_sub.get_output_port(), ft.GetInputPort("ft"))
    builder.Connect(reader.GetOutputPort("joint_position_measured"),
                    ft.GetInputPort("joint_position_measured"))
    builder.Connect(reader.GetOutputPort("robot_position"), writer.GetInputPort("robot_position"))
    builder.Connect(writer.GetOutputPort("command"), publisher.get_input_port())
    if interface == "position":
        streamer = builder.AddNamedSystem("position_streamer", PositionStreamer(
            seat, period, arm.joint_velocity_limit_rad_per_s,
            arm.joint_acceleration_limit_rad_per_s2, arm.min_joint_move_rad))
        builder.Connect(streamer.GetOutputPort("joint_velocity_command"),
                        writer.GetInputPort("joint_velocity_command"))
        builder.ExportInput(streamer.GetInputPort("joint_position_command"), "joint_position_command")
        builder.ExportOutput(streamer.GetOutputPort("joint_setpoint"), "joint_setpoint")
    else:
        builder.ExportInput(writer.GetInputPort("joint_velocity_command"), "joint_velocity_command")
    builder.ExportOutput(reader.GetOutputPort("joint_position_measured"), "joint_position_measured")
    builder.ExportOutput(ft.GetOutputPort("wrench_measured"), "wrench_measured")
    diagram = builder.Build()
    diagram.set_name("clamp_station_interface")
    return ClampStationInterface(diagram, config, robot, kinematics, seat, start,
                                 arm_joint_stiffness(kinematics, config), interface, lcm,
                                 reader, ft)


def lcm_station_factory(robot: RobotConfig, lcm_url: str | None = None):
    """A ``make_station`` for ``experiments.runner.run_station``: the interface to the arm
    at ``lcm_url`` (default ``robot.lcm_url``), connected when the run builds it."""
    from pydrake.lcm import DrakeLcm

    url = lcm_url or robot.lcm_url

    def make(config, meshcat=None, interface="position", trial=None):
        station = MakeClampStationInterface(config, DrakeLcm(url), robot, interface)
        CTRL_C.install()  # from here to ``finish``, Ctrl-C stops the run at its next period
        return station

    return make


def robot_station(config: RobotConfig, robot: str | None, lcm_url: str | None):
    """``--robot lcm --lcm-url URL`` as (the summary's ``robot`` and ``lcm_url`` with a
    ``line`` to say, the station factory for ``run_station``); ({}, None) for the
    simulated station."""
    if robot != "lcm":
        return {}, None
    url = lcm_url or config.lcm_url
    line = (f"on the arm: Kinova LCM at {url} (status {config.status_channel}, F/T "
            f"{config.ft_channel}, commands {config.command_channel})")
    return {"robot": "lcm", "lcm_url": url, "line": line}, lcm_station_factory(config, url)

"""The station's twin on a real arm: the same ports, over Drake's Kinova LCM protocol.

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
generator's velocity, feed-forward.  Not a servo loop v = k (q_cmd - q_measured): the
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
seat, removed).

**Timing and safety.**  The diagram runs at the wall clock's pace (``realtime_rate`` 1);
``LcmInterfaceSystem`` hands the received messages to the subscribers at every step.  A
status or F/T stream with no new message for longer than ``robot.stream_timeout_s`` (by
the wall clock, checked every period) ends the run there (``StreamStopped``); after any
end of a run (done, safety stop, stream stop, Ctrl-C) ``finish`` commands zero velocity.
Before anything is built the factory waits up to ``robot.connect_timeout_s`` for both
streams and refuses a first pose more than ``robot.start_tolerance_rad`` from the seat
(``StartPoseError``).
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass

import numpy as np
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from drake_clamp.errors import UserError
from drake_clamp.scenario import RobotConfig, StationConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.devices import deadband_step, rate_limit_step
from drake_clamp.station.station import ClampStation, arm_joint_stiffness, initial_joint_angles

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # m/s^2, the plant's default gravity
ZERO_COMMANDS = 3  # zero-velocity commands sent at the end of a run, one a period


class _CtrlC:
    """Ctrl-C during a run on the arm.  The handler only sets a flag: a KeyboardInterrupt
    raised inside a callback from C++ (an LCM handler, a LeafSystem's update) can be lost
    there, and the arm would keep moving.  The status reader ends the simulation at its next
    period instead, and ``ClampStationInterface.finish`` commands zero velocity and raises
    KeyboardInterrupt (exit 130)."""

    def __init__(self):
        self.pressed = threading.Event()
        self._previous = None

    def install(self) -> None:
        self.pressed.clear()
        if threading.current_thread() is threading.main_thread():  # signals reach only it
            self._previous = signal.signal(signal.SIGINT, lambda signum, frame: self.pressed.set())

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


CTRL_C = _CtrlC()


class StartPoseError(UserError):
    """The arm is not where a run may start: refused before anything moves (exit 2)."""


class StreamStopped(RuntimeError):
    """A status or F/T stream stopped (or never started): the run ended there (exit 1)."""


# ---- the joint mapping and the wrench, plain functions ------------------------------------

def station_angles(q_robot, robot: RobotConfig) -> np.ndarray:
    """The station's 3 joint angles from the arm's ``num_joints`` (rad)."""
    q = np.asarray(q_robot, dtype=float)
    index = np.asarray(robot.station_joints) - 1
    return np.asarray(robot.joint_signs) * q[index] + np.asarray(robot.joint_offsets_rad)


def robot_angles(theta, robot: RobotConfig, others=None) -> np.ndarray:
    """The arm's ``num_joints`` angles with the station's at ``theta`` and the others at
    ``others`` (default 0): the inverse of ``station_angles``."""
    q = np.zeros(robot.num_joints) if others is None else np.array(others, dtype=float)
    index = np.asarray(robot.station_joints) - 1
    q[index] = (np.asarray(theta, dtype=float) - robot.joint_offsets_rad) / np.asarray(robot.joint_signs)
    return q


def robot_velocities(v_station, robot: RobotConfig) -> np.ndarray:
    """The arm's ``num_joints`` joint velocities: the station's 3 mapped, 0 elsewhere."""
    v = np.zeros(robot.num_joints)
    v[np.asarray(robot.station_joints) - 1] = np.asarray(robot.joint_signs) * np.asarray(v_station)
    return v


def station_velocities(v_robot, robot: RobotConfig) -> np.ndarray:
    """The station's 3 joint velocities from the arm's."""
    v = np.asarray(v_robot, dtype=float)
    return np.asarray(robot.joint_signs) * v[np.asarray(robot.station_joints) - 1]


def _sensor_geometry(robot: RobotConfig):
    R_ST = RollPitchYaw(robot.sensor_to_contact_rpy_rad).ToRotationMatrix().matrix()
    return (R_ST, np.asarray(robot.contact_position_m, dtype=float),
            np.asarray(robot.tool_center_of_mass_m, dtype=float), float(robot.tool_mass_kg))


def contact_rotation(kinematics: ArmKinematics, theta) -> np.ndarray:
    """R_WT, the tool-contact frame's orientation in the world at the station's angles
    (the planar arm: a rotation about world y by the tool's pitch + pi/2)."""
    pitch = kinematics.tool_pose(theta)[2]
    return RotationMatrix.MakeYRotation(pitch + np.pi / 2).matrix()


def contact_wrench(reading, R_WT, robot: RobotConfig) -> np.ndarray:
    """[F_z, F_x, T_y] (N, N, N m) the tool applies to the workpiece, in the tool-contact
    frame T, from a sensor ``reading`` [fx, fy, fz, tx, ty, tz] (the tool's load on the
    sensor at S, in S) with the tool's weight removed at the orientation ``R_WT``."""
    R_ST, p, c, m = _sensor_geometry(robot)
    reading = np.asarray(reading, dtype=float)
    g_S = (R_WT @ R_ST.T).T @ GRAVITY_W
    f_c = reading[:3] - m * g_S  # the contact's load on the tool, at S
    tau_c = reading[3:] - np.cross(c, m * g_S)
    f_push = R_ST.T @ -f_c
    tau_push = R_ST.T @ -(tau_c - np.cross(p, f_c))  # about the contact point
    return np.array([f_push[2], f_push[0], tau_push[1]])


def sensor_reading(wrench, R_WT, robot: RobotConfig, bias=None) -> np.ndarray:
    """The inverse of ``contact_wrench``: what the sensor reads (``bias`` added, 6) when the
    tool applies ``wrench`` = [F_z, F_x, T_y] (and nothing else) at orientation ``R_WT``."""
    R_ST, p, c, m = _sensor_geometry(robot)
    F_z, F_x, T_y = np.asarray(wrench, dtype=float)
    g_S = (R_WT @ R_ST.T).T @ GRAVITY_W
    f_c = -(R_ST @ np.array([F_x, 0.0, F_z]))
    tau_c = -(R_ST @ np.array([0.0, T_y, 0.0])) + np.cross(p, f_c)
    out = np.r_[f_c + m * g_S, tau_c + np.cross(c, m * g_S)]
    return out if bias is None else out + np.asarray(bias, dtype=float)


def zero_command(robot: RobotConfig, utime: int, q_robot=None) -> lcmt_jaco_command:
    """An ``lcmt_jaco_command`` of zero joint and finger velocities."""
    return jaco_command(robot, utime, np.zeros(robot.num_joints), q_robot)


def jaco_command(robot: RobotConfig, utime: int, v_robot, q_robot=None) -> lcmt_jaco_command:
    msg = lcmt_jaco_command()
    msg.utime = int(utime)
    msg.num_joints = robot.num_joints
    msg.joint_position = [float(x) for x in (np.zeros(robot.num_joints) if q_robot is None
                                             else q_robot)]
    msg.joint_velocity = [float(x) for x in v_robot]
    msg.num_fingers = robot.num_fingers
    msg.finger_position = [0.0] * robot.num_fingers
    msg.finger_velocity = [0.0] * robot.num_fingers
    return msg


# ---- the LeafSystems -----------------------------------------------------------------------

class _StreamWatch:
    """The staleness test both readers share: the watch state [last stamp, wall time it was
    first seen (0 before the first update), stopped, the gap that stopped it (s), the run's
    time then (s)]."""

    def __init__(self, what: str, timeout_s: float, connect_timeout_s: float):
        self.what, self.timeout, self.connect_timeout = what, float(timeout_s), float(connect_timeout_s)

    def fresh(self, watch: np.ndarray, stamp: int, has_data: bool, t: float = 0.0):
        """(new data this period, the stop message or None); updates ``watch`` in place."""
        now = time.monotonic()
        if watch[1] == 0.0:
            watch[1] = now
            watch[0] = -1.0
        if has_data and stamp != watch[0]:
            watch[0], watch[1] = stamp, now
            return True, None
        limit = self.timeout if watch[0] >= 0 else self.connect_timeout
        if now - watch[1] > limit:
            watch[2], watch[3], watch[4] = 1.0, now - watch[1], t
            return False, self.stopped(watch)
        return False, None

    def stopped(self, watch) -> str | None:
        """What stopped, in words, or None."""
        if not watch[2]:
            return None
        if watch[0] < 0:
            return f"the {self.what} sent nothing for {watch[3]:.1f} s"
        return (f"the {self.what} stopped: no new message for {1e3 * watch[3]:.0f} ms (more "
                f"than {1e3 * self.timeout:.0f} ms, robot.stream_timeout_s) at t = "
                f"{watch[4]:.2f} s")


class JacoStatusReader(LeafSystem):
    """Input ``status`` (``lcmt_jaco_status``); state output ``joint_position_measured``
    (the station's 3 angles, rad, ``initial_position`` until the first message) and
    ``robot_position`` (the arm's ``num_joints``), sampled every ``period_s``.  A stream
    with no new message for longer than ``robot.stream_timeout_s`` latches ``stopped``
    and ends the simulation (ReachedTermination)."""

    def __init__(self, robot: RobotConfig, initial_position, period_s: float):
        super().__init__()
        self._robot = robot
        self._watch = _StreamWatch(f"status stream ({robot.status_channel})",
                                   robot.stream_timeout_s, robot.connect_timeout_s)
        self._status = self.DeclareAbstractInputPort("status", AbstractValue.Make(lcmt_jaco_status()))
        self._q = self.DeclareDiscreteState(np.asarray(initial_position, dtype=float))
        self._q_robot = self.DeclareDiscreteState(robot_angles(initial_position, robot))
        self._watch_state = self.DeclareDiscreteState(np.zeros(5))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_measured", self._q)
        self.DeclareStateOutputPort("robot_position", self._q_robot)

    def _update(self, context, discrete_state):
        if CTRL_C.pressed.is_set():
            return EventStatus.ReachedTermination(self, "interrupted (Ctrl-C)")
        msg = self._status.Eval(context)
        watch = discrete_state.get_mutable_value(self._watch_state)
        if watch[2]:
            return EventStatus.DidNothing()
        new, stopped = self._watch.fresh(watch, msg.utime,
                                         msg.num_joints >= self._robot.num_joints,
                                         context.get_time())
        if stopped:
            return EventStatus.ReachedTermination(self, stopped)
        if new:
            q = np.asarray(msg.joint_position[: self._robot.num_joints], dtype=float)
            discrete_state.set_value(self._q_robot, q)
            discrete_state.set_value(self._q, station_angles(q, self._robot))
        return EventStatus.Succeeded()

    def stopped(self, context) -> str | None:
        return self._watch.stopped(context.get_discrete_state(self._watch_state).get_value())


class ForceTorqueReader(LeafSystem):
    """Inputs ``ft`` (``lcmt_force_torque``) and ``joint_position_measured`` (rad); state
    output ``wrench_measured`` ([F_z, F_x, T_y], ``contact_wrench`` at the measured pose,
    tared until ``tare_time_s``), every ``period_s``.  Its stream watched as the status's."""

    def __init__(self, robot: RobotConfig, kinematics: ArmKinematics, period_s: float,
                 tare_time_s: float):
        super().__init__()
        self._robot = robot
        self._kinematics = kinematics
        self._tare_time = float(tare_time_s)
        self._watch = _StreamWatch(f"F/T stream ({robot.ft_channel})", robot.stream_timeout_s,
                                   robot.connect_timeout_s)
        self._ft = self.DeclareAbstractInputPort("ft", AbstractValue.Make(lcmt_force_torque()))
        self._q = self.DeclareVectorInputPort("joint_position_measured", 3)
        self._wrench = self.DeclareDiscreteState(3)
        self._offset = self.DeclareDiscreteState(3)
        self._watch_state = self.DeclareDiscreteState(np.zeros(5))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("wrench_measured", self._wrench)

    def _update(self, context, discrete_state):
        msg = self._ft.Eval(context)
        watch = discrete_state.get_mutable_value(self._watch_state)
        if watch[2]:
            return EventStatus.DidNothing()
        new, stopped = self._watch.fresh(watch, msg.timestamp, msg.timestamp != 0,
                                         context.get_time())
        if stopped:
            return EventStatus.ReachedTermination(self, stopped)
        if not new:
            return EventStatus.Succeeded()
        R_WT = contact_rotation(self._kinematics, self._q.Eval(context))
        w = contact_wrench([msg.fx, msg.fy, msg.fz, msg.tx, msg.ty, msg.tz], R_WT, self._robot)
        if context.get_time() <= self._tare_time + 1e-12:
            discrete_state.set_value(self._offset, w)
            offset = w
        else:
            offset = context.get_discrete_state(self._offset).get_value()
        discrete_state.set_value(self._wrench, w - offset)
        return EventStatus.Succeeded()

    def stopped(self, context) -> str | None:
        return self._watch.stopped(context.get_discrete_state(self._watch_state).get_value())


class PositionStreamer(LeafSystem):
    """The position interface as streamed velocities: input ``joint_position_command``
    (rad); each ``period_s`` the minimum-move deadband (``min_move_rad``) on the set-point
    and one step of the trajectory generator (``rate_limit_step``) from ``initial_position``;
    state outputs ``joint_velocity_command`` (rad/s, the generator's motion this period)
    and ``joint_setpoint`` (rad)."""

    def __init__(self, initial_position, period_s: float, velocity_limit_rad_per_s,
                 acceleration_limit_rad_per_s2: float, min_move_rad: float):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._n = n = len(q0)
        self._dt = float(period_s)
        self._limit = list(velocity_limit_rad_per_s)
        self._accel = float(acceleration_limit_rad_per_s2)
        self._min_move = float(min_move_rad)
        self._command = self.DeclareVectorInputPort("joint_position_command", n)
        self._setpoint = self.DeclareDiscreteState(q0)
        self._reference = self.DeclareDiscreteState(np.r_[q0, np.zeros(n)])
        self._velocity = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_velocity_command", self._velocity)
        self.DeclareStateOutputPort("joint_setpoint", self._setpoint)

    def _update(self, context, discrete_state):
        n, dt = self._n, self._dt
        held = context.get_discrete_state(self._setpoint).get_value()
        reference = context.get_discrete_state(self._reference).get_value()
        q_ref, v_ref = rate_limit_step(reference[:n], reference[n:], held, self._limit,
                                       self._accel, dt)
        discrete_state.set_value(self._velocity, [(b - a) / dt for a, b in zip(reference[:n], q_ref)])
        discrete_state.set_value(self._reference, q_ref + v_ref)
        discrete_state.set_value(self._setpoint, deadband_step(
            held, self._command.Eval(context), self._min_move))


class JacoCommandWriter(LeafSystem):
    """Inputs ``joint_velocity_command`` (the station's 3, rad/s) and ``robot_position``
    (the arm's last reported angles); sampled every ``period_s`` into state, output
    ``command`` (``lcmt_jaco_command``: the arm's joint velocities, zero for the joints the
    station does not use and for the fingers)."""

    def __init__(self, robot: RobotConfig, period_s: float):
        super().__init__()
        self._robot = robot
        self._v_in = self.DeclareVectorInputPort("joint_velocity_command", 3)
        self._q_in = self.DeclareVectorInputPort("robot_position", robot.num_joints)
        self._v = self.DeclareDiscreteState(robot.num_joints)
        self._q = self.DeclareDiscreteState(robot.num_joints)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "command", lambda: AbstractValue.Make(lcmt_jaco_command()), self._calc,
            prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._v, robot_velocities(self._v_in.Eval(context), self._robot))
        discrete_state.set_value(self._q, self._q_in.Eval(context))

    def _calc(self, context, output):
        output.set_value(jaco_command(
            self._robot, int(round(1e6 * context.get_time())),
            context.get_discrete_state(self._v).get_value(),
            context.get_discrete_state(self._q).get_value()))


# ---- the interface -------------------------------------------------------------------------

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
        """What stopped the run (``"the status stream (CHANNEL) stopped: ..."``), or None."""
        for reader in (self.status_reader, self.ft_reader):
            what = reader.stopped(reader.GetMyContextFromRoot(root_context))
            if what:
                return what
        return None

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
        failing (``failed``: an exception), ``StreamStopped`` if a stream stopped it."""
        try:
            self.command_zero()
        finally:
            CTRL_C.restore()
        if CTRL_C.pressed.is_set():
            raise KeyboardInterrupt
        if failed:
            return
        stopped = self.stream_stop(root_context)
        if stopped:
            raise StreamStopped(f"{stopped}; commanded zero velocity and stopped the run")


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
    ``StreamStopped`` or ``StartPoseError``, and nothing is commanded."""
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

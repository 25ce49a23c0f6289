"""The LeafSystems of the station's twin on the arm: the status and F/T readers (each with
its stream's watchdog, ``watchdog.StreamWatch``, on the wall clock ``clock``), the position
interface streamed as velocities and the command writer.  Each does its work in a periodic
discrete update and publishes from its state.
"""

from __future__ import annotations

import time

import numpy as np
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_clamp.scenario import RobotConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.devices import deadband_step, rate_limit_step
from drake_clamp.station.kinova.messages import (PLANAR, contact_rotation, contact_wrench6,
                                                 jaco_command, robot_angles, robot_velocities,
                                                 station_angles)
from drake_clamp.station.kinova.watchdog import CTRL_C, STOPPED, StreamWatch

# The mounting check's floor: eight standard deviations of the Mini45's F_y noise (its
# resolution, 1/16 N): the noise of a correctly mounted sensor does not reach it in any
# run (a chance under 1e-14 a sample, 100 samples a second).
PLANE_FLOOR_N = 0.5


class JacoStatusReader(LeafSystem):
    """Input ``status`` (``lcmt_jaco_status``); state output ``joint_position_measured``
    (the station's 3 angles, rad, ``initial_position`` until the first message; the last
    message's while the next is late) and ``robot_position`` (the arm's ``num_joints``),
    sampled every ``period_s``.  Its watchdog counts the late messages (more than
    ``robot.late_message_s`` after the one before); a stream with no new message for longer
    than ``robot.stream_timeout_s`` latches ``stopped`` and ends the simulation
    (ReachedTermination).

    .. pydrake_system::

        name: JacoStatusReader
        input_ports:
        - status
        output_ports:
        - joint_position_measured
        - robot_position
    """

    def __init__(self, robot: RobotConfig, initial_position, period_s: float,
                 clock=time.monotonic):
        super().__init__()
        self._robot = robot
        self._watch = StreamWatch(f"status stream ({robot.status_channel})",
                                   robot.late_message_s, robot.stream_timeout_s,
                                   robot.connect_timeout_s, clock)
        self._status = self.DeclareAbstractInputPort("status", AbstractValue.Make(lcmt_jaco_status()))
        self._q = self.DeclareDiscreteState(np.asarray(initial_position, dtype=float))
        self._q_robot = self.DeclareDiscreteState(robot_angles(initial_position, robot))
        self._watch_state = self.DeclareDiscreteState(StreamWatch.new_watch())
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_measured", self._q)
        self.DeclareStateOutputPort("robot_position", self._q_robot)

    def _update(self, context, discrete_state):
        if CTRL_C.pressed.is_set():
            return EventStatus.ReachedTermination(self, "interrupted (Ctrl-C)")
        msg = self._status.Eval(context)
        watch = discrete_state.get_mutable_value(self._watch_state)
        if watch[STOPPED]:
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
        """What stopped the stream, in words, or None."""
        return self._watch.stopped(self.watch(context))

    def watch(self, context) -> np.ndarray:
        """The watch state (``watchdog.StreamWatch``)."""
        return context.get_discrete_state(self._watch_state).get_value()


class ForceTorqueReader(LeafSystem):
    """Inputs ``ft`` (``lcmt_force_torque``) and ``joint_position_measured`` (rad); state
    output ``wrench_measured`` ([F_z, F_x, T_y] of ``contact_wrench6`` at the measured
    pose, tared until ``tare_time_s``), every ``period_s``.  Its stream watched as the
    status's (the last message's wrench held while the next is late).

    The mounting check: the arm clamps in its plane, so after the tare the load the tool
    applies out of it, |F_y|, stays within ``PLANE_FLOOR_N`` + ``robot.out_of_plane_fraction``
    times the load in it, |(F_x, F_z)|; a sensor turned about the tool axis or tilted
    about its x, and set otherwise in ``robot.sensor_to_contact_rpy_rad``, reads a part of
    the in-plane load as F_y.  Over it the reader latches ``mounting_error`` and ends the
    simulation (ReachedTermination) at the first increment that loads the tool enough.

    .. pydrake_system::

        name: ForceTorqueReader
        input_ports:
        - ft
        - joint_position_measured
        output_ports:
        - wrench_measured
    """

    def __init__(self, robot: RobotConfig, kinematics: ArmKinematics, period_s: float,
                 tare_time_s: float, clock=time.monotonic):
        super().__init__()
        self._robot = robot
        self._kinematics = kinematics
        self._tare_time = float(tare_time_s)
        self._watch = StreamWatch(f"F/T stream ({robot.ft_channel})", robot.late_message_s,
                                   robot.stream_timeout_s, robot.connect_timeout_s, clock)
        self._ft = self.DeclareAbstractInputPort("ft", AbstractValue.Make(lcmt_force_torque()))
        self._q = self.DeclareVectorInputPort("joint_position_measured", 3)
        self._wrench = self.DeclareDiscreteState(3)
        self._offset = self.DeclareDiscreteState(6)
        self._watch_state = self.DeclareDiscreteState(StreamWatch.new_watch())
        self._plane = self.DeclareDiscreteState(4)  # [tripped, |F_y|, |(F_x, F_z)|, t]
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("wrench_measured", self._wrench)

    def _update(self, context, discrete_state):
        msg = self._ft.Eval(context)
        watch = discrete_state.get_mutable_value(self._watch_state)
        plane = discrete_state.get_mutable_value(self._plane)
        if watch[STOPPED] or plane[0]:
            return EventStatus.DidNothing()
        t = context.get_time()
        new, stopped = self._watch.fresh(watch, msg.timestamp, msg.timestamp != 0, t)
        if stopped:
            return EventStatus.ReachedTermination(self, stopped)
        if not new:
            return EventStatus.Succeeded()
        R_WT = contact_rotation(self._kinematics, self._q.Eval(context))
        w = contact_wrench6([msg.fx, msg.fy, msg.fz, msg.tx, msg.ty, msg.tz], R_WT, self._robot)
        if t <= self._tare_time + 1e-12:
            discrete_state.set_value(self._offset, w)
            offset = w
        else:
            offset = context.get_discrete_state(self._offset).get_value()
        w = w - offset
        discrete_state.set_value(self._wrench, w[PLANAR])
        out, within = abs(w[1]), float(np.hypot(w[0], w[2]))
        if out > PLANE_FLOOR_N + self._robot.out_of_plane_fraction * within:
            plane[:] = 1.0, out, within, t
            return EventStatus.ReachedTermination(self, self._mounting_line(plane))
        return EventStatus.Succeeded()

    def mounting_error(self, context) -> str | None:
        """The mounting check's line, or None."""
        plane = context.get_discrete_state(self._plane).get_value()
        return self._mounting_line(plane) if plane[0] else None

    def _mounting_line(self, plane) -> str:
        fraction = self._robot.out_of_plane_fraction
        return (f"the F/T reading has F_y = {plane[1]:.2f} N out of the arm's plane with "
                f"{plane[2]:.2f} N in it at t = {plane[3]:.2f} s (more than {PLANE_FLOOR_N:g} N + "
                f"{fraction:g} of it, robot.out_of_plane_fraction): the sensor's mounting is "
                "not the one in robot.sensor_to_contact_rpy_rad (a sensor turned about the tool "
                "axis or tilted reads in-plane load out of the plane)")

    def stopped(self, context) -> str | None:
        """What stopped the stream, in words, or None."""
        return self._watch.stopped(self.watch(context))

    def watch(self, context) -> np.ndarray:
        """The watch state (``watchdog.StreamWatch``)."""
        return context.get_discrete_state(self._watch_state).get_value()


class PositionStreamer(LeafSystem):
    """The position interface as streamed velocities: input ``joint_position_command``
    (rad); each ``period_s`` the minimum-move deadband (``min_move_rad``) on the set-point
    and one step of the trajectory generator (``rate_limit_step``) from ``initial_position``;
    state outputs ``joint_velocity_command`` (rad/s, the generator's motion this period)
    and ``joint_setpoint`` (rad).

    .. pydrake_system::

        name: PositionStreamer
        input_ports:
        - joint_position_command
        output_ports:
        - joint_velocity_command
        - joint_setpoint
    """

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
    station does not use and for the fingers).

    .. pydrake_system::

        name: JacoCommandWriter
        input_ports:
        - joint_velocity_command
        - robot_position
        output_ports:
        - command
    """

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

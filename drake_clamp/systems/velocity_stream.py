"""Joint moves streamed as joint velocities at 100 Hz, the way Kinova's API drives a joint
(docs/spatial.md, "Clamping on the spatial station").

The MICO's 0.005 rad minimum move (thesis appendix B) was measured for commanded position
moves, and the station models it on the position interface only (``devices.ArmInterface``:
streamed velocities are integrated without it).  A controller that thinks in moves (the
spatial clamp's step machine: "add dtheta to the joints") can still use the velocity
interface: this system turns each new target into a velocity stream that integrates to it.

**The move.**  When the target (``joint_position_command``) changes, the remaining motion
r = target - streamed is planned: the move takes T, the position interface's own time for the
longest joint (``devices.synchronized_move_time``: the arm's velocity and acceleration
limits), rounded up to whole periods, N = ceil(T / period) (at least 1), and every joint
moves at the constant velocity r_j / (N period), so all arrive together.  Under the same
duration as the position interface, a constant velocity is the mean of its trapezoid: lower
peaks, a step at each end that the servo's velocity lag smooths.

**A velocity deadband** (``station.arm.velocity_deadband_rad_per_s``, off by default: no
joint-level figure is published; Kinova's users report 0.2 rad/s for Cartesian velocity
commands, kinova-ros issue 205).  A joint whose velocity would fall below it moves at the
deadband or faster for fewer periods: N_j = floor(|r_j| / (deadband period)), velocity
r_j / (N_j period), so it still arrives exactly, within the move's N periods.  A share
smaller than one period at the deadband (``smallest_move``) cannot be made and is held;
the clamp plans its moves with that smallest move.

Feed-forward, as the replays and the real-arm bridge stream (docs/hardware.md): no servo
loop on the measured angles.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.station.devices import synchronized_move_time


def stream_plan(remaining, velocity_limit, acceleration_limit: float, period_s: float,
                deadband_rad_per_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The stream of one move of ``remaining`` (rad, per joint): (each joint's velocity, rad/s,
    and how many periods it moves at it).  ``velocity_limit`` (rad/s, per joint) and
    ``acceleration_limit`` (rad/s^2) set the move's time as the position interface's;
    ``deadband_rad_per_s``: no joint moves slower (see the module docstring)."""
    r = np.asarray(remaining, dtype=float)
    limit = np.broadcast_to(np.asarray(velocity_limit, dtype=float), r.shape)
    duration = max(synchronized_move_time(abs(d), v, acceleration_limit)
                   for d, v in zip(r, limit))
    n = max(1, math.ceil(duration / period_s - 1e-9))
    periods = np.where(r != 0.0, float(n), 0.0)
    if deadband_rad_per_s > 0.0:
        slow = np.abs(r) < deadband_rad_per_s * n * period_s * (1.0 - 1e-12)
        fewer = np.floor(np.abs(r) / (deadband_rad_per_s * period_s) + 1e-9)
        periods = np.where(slow, fewer, periods)
    velocity = r / (np.maximum(periods, 1.0) * period_s)
    if deadband_rad_per_s > 0.0:  # at the deadband exactly, not a rounding below it
        velocity = np.sign(r) * np.maximum(np.abs(velocity), deadband_rad_per_s)
    return np.where(periods > 0, velocity, 0.0), periods


class JointVelocityStream(LeafSystem):
    """Moves to the commanded angles, streamed as joint velocities (the module docstring).

    .. pydrake_system::

        name: JointVelocityStream
        input_ports:
        - joint_position_command
        output_ports:
        - joint_velocity_command

    ``joint_position_command`` (rad, the target); ``joint_velocity_command`` (rad/s, this
    period's).  Discrete state, updated every ``period_s``: the streamed angles (the
    integral of the velocities sent, from ``initial_position``), the planned target, each
    joint's velocity and periods left, and the output velocity.  ``velocity_limit_rad_per_s``
    (per joint), ``acceleration_limit_rad_per_s2`` and ``velocity_deadband_rad_per_s``: the
    arm's (``station.arm``)."""

    def __init__(self, initial_position, period_s: float, velocity_limit_rad_per_s,
                 acceleration_limit_rad_per_s2: float, velocity_deadband_rad_per_s: float = 0.0):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        n = len(q0)
        self._dt = float(period_s)
        self._limit = np.broadcast_to(np.asarray(velocity_limit_rad_per_s, dtype=float), (n,)).copy()
        self._accel = float(acceleration_limit_rad_per_s2)
        self._deadband = float(velocity_deadband_rad_per_s)
        self._command = self.DeclareVectorInputPort("joint_position_command", n)
        self._streamed = self.DeclareDiscreteState(q0)
        self._target = self.DeclareDiscreteState(q0)
        self._plan = self.DeclareDiscreteState(2 * n)  # [velocity (n), periods left (n)]
        self._velocity = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_velocity_command", self._velocity)

    @property
    def smallest_move_rad(self) -> float:
        """The smallest joint move the stream makes: one period at the velocity deadband
        (rad; 0 without one)."""
        return self._deadband * self._dt

    def streamed(self, context) -> np.ndarray:
        """The angles the velocities sent so far integrate to (rad)."""
        return context.get_discrete_state(self._streamed).get_value().copy()

    def _update(self, context, discrete_state):
        target = self._command.Eval(context)
        streamed = discrete_state.get_mutable_value(self._streamed)
        plan = discrete_state.get_mutable_value(self._plan)
        n = len(streamed)
        if np.any(target != discrete_state.get_value(self._target)):
            discrete_state.set_value(self._target, target)
            velocity, periods = stream_plan(target - streamed, self._limit, self._accel,
                                            self._dt, self._deadband)
            plan[:n], plan[n:] = velocity, periods
        moving = plan[n:] > 0
        v = np.where(moving, plan[:n], 0.0)
        plan[n:] = np.where(moving, plan[n:] - 1.0, 0.0)
        streamed += v * self._dt
        discrete_state.set_value(self._velocity, v)


def add_joint_velocity_stream(builder, station, name: str = "velocity_stream"
                              ) -> JointVelocityStream:
    """Adds a ``JointVelocityStream`` named ``name`` from the station's seat, with its arm's
    limits and velocity deadband (``station.config.arm``, six joints through
    ``spatial_station.per_joint``), and connects its output to the station's
    ``joint_velocity_command`` (a station built with ``interface="velocity"``); the caller
    connects its ``joint_position_command``."""
    from drake_clamp.station.spatial_station import per_joint
    diagram = station.diagram
    if not diagram.HasInputPort("joint_velocity_command"):
        raise ValueError("the joint velocity stream needs a station built on the velocity "
                        "interface (interface='velocity')")
    arm = station.config.arm
    stream = builder.AddNamedSystem(name, JointVelocityStream(
        station.initial_joint_angles, arm.command_period_s,
        per_joint(arm.joint_velocity_limit_rad_per_s), arm.joint_acceleration_limit_rad_per_s2,
        arm.velocity_deadband_rad_per_s))
    builder.Connect(stream.GetOutputPort("joint_velocity_command"),
                    diagram.GetInputPort("joint_velocity_command"))
    return stream

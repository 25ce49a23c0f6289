"""The robot's and the sensor's real limits, the station's kinematic read-outs and the
Meshcat wrench arrows.

``ArmInterface`` is the arm's servo interface (command latency, minimum-move deadband,
trajectory generator or velocity integration, motor lag) and ``StationSensors`` holds what
the station measures (joint encoders, the F/T sensor).  Both are discrete: each does all of
its work in one periodic update per period, sampling its inputs at the start of the period,
and publishes from its state through state output ports (no direct feedthrough, no Python
output callbacks: every Python callback costs a round trip through the interpreter at
100 Hz).  ``StationObserver`` (the planar station's) and ``SpatialObserver`` (the spatial
station's) give kinematic read-outs for evaluation, computed only when something asks for
them.  The device models themselves are the plain functions below, each
tested by hand.  All state lives in the Context.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import LeafSystem

from drake_clamp.station.arm import tool_pose_from_transform


def deadband_step(held, command, min_move_rad) -> list[float]:
    """The minimum achievable joint move (thesis appendix B): each joint's held set-point
    takes the commanded angle only when the command differs from it by at least
    ``min_move_rad`` (one value or one per joint); a smaller change produces no motion.
    Angles in rad, as sequences of floats (NumPy arrays or lists); a list out."""
    held = _floats(held)
    per_joint = isinstance(min_move_rad, (list, tuple)) or np.ndim(min_move_rad)
    minimum = _floats(min_move_rad) if per_joint else [float(min_move_rad)] * len(held)
    # A tiny tolerance so that a command of exactly min_move (in floating point) moves.
    return [c if abs(c - h) >= m - 1e-12 else h
            for h, c, m in zip(held, _floats(command), minimum)]


def _floats(values) -> list[float]:
    return values.tolist() if isinstance(values, np.ndarray) else [float(x) for x in values]


def lag_factor(time_constant_s, period_s: float) -> np.ndarray:
    """The exact discrete first-order lag over one period: 1 - exp(-dt / tau); 1 for tau = 0."""
    tau = np.asarray(time_constant_s, dtype=float)
    return np.where(tau > 0, -np.expm1(-period_s / np.maximum(tau, 1e-300)), 1.0)


def synchronized_move_time(distance: float, velocity_limit: float,
                           acceleration_limit: float) -> float:
    """Rest-to-rest time (s) of a trapezoidal (or, for short moves, triangular) move of
    ``distance`` (rad, >= 0) under the velocity and acceleration limits."""
    v, a = velocity_limit, acceleration_limit
    return distance / v + v / a if distance >= v * v / a else 2.0 * math.sqrt(distance / a)


def rate_limit_step(q, v, setpoint, velocity_limit, acceleration_limit: float,
                    period_s: float) -> tuple[list[float], list[float]]:
    """One period of the position interface's trajectory generator: the reference [q, v]
    (rad, rad/s) moves towards ``setpoint`` within the velocity limits (rad/s, per joint)
    and the acceleration limit (rad/s^2), a trapezoidal (or, for short moves, triangular)
    velocity profile that brakes in time to stop at the set-point.  Joints move
    synchronized: each joint's limits are scaled so that it takes as long as the slowest
    joint of the move (velocity by s, acceleration by s^2, s = its own time over the
    slowest's), so all start and stop together, on a straight line in joint space.

    Sequences of floats in (NumPy arrays or lists), lists out: written joint by joint on
    Python floats, which for three joints is several times faster than NumPy's per-call
    overhead, and it runs every command period."""
    dt = period_s
    q, v, setpoint, limits = _floats(q), _floats(v), _floats(setpoint), _floats(velocity_limit)
    errors = [s - x for s, x in zip(setpoint, q)]
    if not any(errors) and not any(v):
        return q, v  # at rest on the set-point
    times = [synchronized_move_time(abs(e), limit, acceleration_limit)
             for e, limit in zip(errors, limits)]
    slowest = max(times)
    q_new, v_new = [], []
    for x, speed, error, limit, time in zip(q, v, errors, limits, times):
        scale = time / slowest if slowest > 0 else 1.0
        limit *= scale
        a = max(acceleration_limit * scale * scale, 1e-12)
        # The fastest speed from which the joint can still brake to a stop at the set-point,
        # braking by a * dt each period: v with v dt + (v - a dt) dt + ... = |error|.
        brake = a * dt / 2
        stoppable = math.copysign(math.sqrt(2 * a * abs(error) + brake * brake) - brake, error)
        speed = min(max(min(max(stoppable, -limit), limit), speed - a * dt), speed + a * dt)
        if abs(speed * dt) >= abs(error):  # reaches the set-point this step
            q_new.append(x + error)
            v_new.append(0.0)
        else:
            q_new.append(x + speed * dt)
            v_new.append(speed)
    return q_new, v_new


def quantize(q, resolution_rad) -> np.ndarray:
    """Joint angles rounded to the encoder's ``resolution_rad`` (one value or one per joint;
    0 = no rounding)."""
    q = np.asarray(q, dtype=float)
    r = np.broadcast_to(np.asarray(resolution_rad, dtype=float), q.shape)
    return np.where(r > 0, np.rint(q / np.where(r > 0, r, 1.0)) * r, q)


def velocity_deadband(command, deadband_rad_per_s: float) -> list[float]:
    """A joint velocity command (rad/s) smaller in magnitude than the deadband produces no
    motion: that joint's command becomes 0; the others pass unchanged."""
    return [v if abs(v) >= deadband_rad_per_s else 0.0 for v in _floats(command)]


def streamed_arrivals(cycle: int, rate_hz: float, period_s: float) -> int:
    """How many commands, streamed at ``rate_hz`` from t = 0, reach the arm in its command
    cycle ``cycle`` (the cycle at t_k = k period_s takes those sent in (t_(k-1), t_k]).
    Exactly one for every cycle at rate_hz = 1 / period_s; 0 or 1 slower; 1 or 2 faster."""
    def sent_by(k):  # commands sent at m / rate_hz <= k period_s, m = 0, 1, ...
        return math.floor(k * period_s * rate_hz + 1e-9) + 1 if k >= 0 else 0
    return sent_by(cycle) - sent_by(cycle - 1)


class ArmInterface(LeafSystem):
    """The arm's servo interface, one update every ``period_s``.

    ``interface="position"``: input ``joint_position_command`` (rad) -> transport delay of
    ``latency_steps`` periods -> minimum-move deadband (``min_move_rad``, one per joint) ->
    the trajectory generator (``rate_limit_step``: velocity limits, rad/s, and the
    acceleration limit, rad/s^2).  ``interface="velocity"``: input
    ``joint_velocity_command`` (rad/s) -> the same delay -> integrated, clipped to the
    velocity limits (the deadband, measured for position commands, does not apply).  Either
    way the motor follows the reference through a first-order lag of
    ``velocity_time_constant_s`` per joint (the servo's velocity-tracking dynamics), and the
    motor state [q_motor, v_motor] is the PD set-point of the series-elastic joints.

    Outputs: ``desired_state`` = [q_motor, v_motor] (rad, rad/s); ``joint_setpoint`` (rad),
    what the servo holds after the deadband (velocity interface: q_motor).

    Each stage reads the previous stage's state of the period before, as separate discrete
    devices would: a position command reaches the deadband after ``latency_steps`` periods,
    the trajectory generator one period later and the motor (through its lag) in that same
    update.  Everything starts at rest at ``initial_position``; the delay holds the initial
    pose (or zero velocity).

    Streaming (Kinova's DSP, see ``ArmConfig``), after the transport delay, at
    ``streaming_rate_hz`` (``streamed_arrivals`` per period).  Velocity commands enter a
    first-in, first-out buffer of ``buffer_size`` entries (a full buffer drops new ones) and
    the arm executes one per period, each for that period; a period that finds the buffer
    empty executes a joint velocity of 0.  Position commands are goals, not steps (the
    kinova-ros README documents the buffer for velocity commands): a period takes the latest
    that arrived in it, and one without an arrival keeps the held set-point.  At exactly
    1 / period_s (the default) every period takes the command that arrived in it and no
    buffer is simulated.  Velocity commands below ``velocity_deadband_rad_per_s`` produce
    no motion.

    .. pydrake_system::

        name: ArmInterface
        input_ports:
        - joint_position_command (or joint_velocity_command)
        output_ports:
        - desired_state
        - joint_setpoint
    """

    def __init__(self, interface: str, initial_position, period_s: float, latency_steps: int,
                 velocity_limit_rad_per_s, velocity_time_constant_s,
                 min_move_rad=0.0, acceleration_limit_rad_per_s2: float | None = None,
                 streaming_rate_hz: float | None = None, buffer_size: int = 2000,
                 velocity_deadband_rad_per_s: float = 0.0):
        super().__init__()
        if interface not in ("position", "velocity"):
            raise ValueError(f"interface must be 'position' or 'velocity' (got {interface!r})")
        if interface == "position" and acceleration_limit_rad_per_s2 is None:
            raise ValueError("the position interface needs an acceleration limit")
        if latency_steps < 0:
            raise ValueError(f"latency_steps must be >= 0 (got {latency_steps})")
        q0 = np.asarray(initial_position, dtype=float)
        self._n = n = len(q0)
        self._position = interface == "position"
        self._dt = float(period_s)
        self._latency = int(latency_steps)
        self._limit = np.broadcast_to(np.asarray(velocity_limit_rad_per_s, dtype=float), (n,)).tolist()
        self._accel = acceleration_limit_rad_per_s2
        self._min_move = np.broadcast_to(np.asarray(min_move_rad, dtype=float), (n,)).tolist()
        self._alpha = lag_factor(velocity_time_constant_s, period_s).tolist()
        self._rate = 1.0 / period_s if streaming_rate_hz is None else float(streaming_rate_hz)
        self._streamed = abs(self._rate * period_s - 1.0) > 1e-9
        self._capacity = int(buffer_size)
        self._deadband = float(velocity_deadband_rad_per_s)
        if self._capacity < 1:
            raise ValueError(f"buffer_size must be >= 1 (got {buffer_size})")
        self._command = self.DeclareVectorInputPort(
            "joint_position_command" if self._position else "joint_velocity_command", n)
        hold = q0 if self._position else np.zeros(n)
        # The command buffer, oldest first (a size-1 placeholder when there is no latency).
        self._buffer = self.DeclareDiscreteState(np.tile(hold, max(self._latency, 1)))
        if self._streamed and not self._position:
            # The arm's buffer: [head, count, capacity x n entries], a ring.
            self._fifo = self.DeclareDiscreteState(np.zeros(2 + self._capacity * n))
        self._setpoint = self.DeclareDiscreteState(q0)
        self._reference = self.DeclareDiscreteState(
            np.concatenate([q0, np.zeros(n)]) if self._position else q0)
        self._motor = self.DeclareDiscreteState(np.concatenate([q0, np.zeros(n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("desired_state", self._motor)
        self.DeclareStateOutputPort("joint_setpoint", self._setpoint)

    def _update(self, context, discrete_state):
        # On Python floats: for three joints that is cheaper than NumPy's per-call overhead,
        # and this runs every command period.  The state is read from ``discrete_state``,
        # which Drake fills with the context's before the update (one call fewer a group);
        # each group is read before it is written.
        n, dt = self._n, self._dt
        command = self._command.Eval(context).tolist()
        if self._latency:
            buffer = discrete_state.get_value(self._buffer).tolist()
            arrived = buffer[:n]
            discrete_state.set_value(self._buffer, buffer[n:] + command)
        else:
            arrived = command
        held = discrete_state.get_value(self._setpoint).tolist()
        if self._streamed and self._position:
            cycle = int(round(context.get_time() / dt))
            if not streamed_arrivals(cycle, self._rate, dt):
                arrived = held  # no new goal this period: the set-point holds
        elif self._streamed:
            arrived = self._buffered(context, discrete_state, arrived)
            if arrived is None:  # the buffer is empty: nothing to execute this period
                arrived = [0.0] * n
        reference = discrete_state.get_value(self._reference).tolist()
        if self._position:
            q_ref, v_ref = rate_limit_step(reference[:n], reference[n:], held, self._limit,
                                           self._accel, dt)
            discrete_state.set_value(self._setpoint, deadband_step(held, arrived, self._min_move))
            discrete_state.set_value(self._reference, q_ref + v_ref)
        else:
            if self._deadband > 0:
                arrived = velocity_deadband(arrived, self._deadband)
            q_ref = [q + min(max(v, -limit), limit) * dt
                     for q, v, limit in zip(reference, arrived, self._limit)]
            discrete_state.set_value(self._reference, q_ref)
        q_motor = discrete_state.get_value(self._motor).tolist()[:n]
        q_new = [q + alpha * (r - q) for q, r, alpha in zip(q_motor, q_ref, self._alpha)]
        discrete_state.set_value(self._motor, q_new + [(b - a) / dt for a, b in zip(q_motor, q_new)])
        if not self._position:
            discrete_state.set_value(self._setpoint, q_new)

    def _buffered(self, context, discrete_state, arrived):
        """This period's arrivals into the arm's buffer, and the command it executes (None
        when the buffer is empty)."""
        n, capacity = self._n, self._capacity
        fifo = discrete_state.get_mutable_value(self._fifo)
        head, count = int(fifo[0]), int(fifo[1])
        entries = fifo[2:].reshape(capacity, n)
        cycle = int(round(context.get_time() / self._dt))
        for _ in range(streamed_arrivals(cycle, self._rate, self._dt)):
            if count < capacity:
                entries[(head + count) % capacity] = arrived
                count += 1
        executed = None
        if count:
            executed = entries[head].tolist()
            head, count = (head + 1) % capacity, count - 1
        fifo[0], fifo[1] = head, count
        return executed


def calibration_error_matrix(accuracy_95_fraction, full_scale, seed: int) -> np.ndarray:
    """One sensor's calibration error E (3x3, rows and columns [F_z, F_x, T_y]): the sensor
    reports (I + E) w.  E_ij is Gaussian with standard deviation
    a_i FS_i / (1.96 FS_j sqrt(3)), so that under a full-scale load on all three channels
    (|w_j| = FS_j) the error of channel i, sum_j E_ij w_j, has standard deviation
    a_i FS_i / 1.96: within the accuracy a_i of full scale at 95% confidence, as ATI states
    it.  The same ``seed`` (the sensor) gives the same E."""
    a = np.asarray(accuracy_95_fraction, dtype=float)
    fs = np.asarray(full_scale, dtype=float)
    std = np.outer(a * fs, 1.0 / fs) / (1.96 * np.sqrt(3.0))
    # A stream of its own: [seed, 2] never coincides with the noise or the trial draw.
    return np.random.default_rng([int(seed), 2]).standard_normal(std.shape) * std


def sensor_mounting_map(angle_rad: float) -> np.ndarray | None:
    """What a planar F/T sensor whose axes are turned by ``angle_rad`` about the tool's y
    (from the tool's axes) reports of the tool-frame wrench [F_z, F_x, T_y], 3 x 3 (None for
    0: aligned).  The force's components in the turned axes: F_z' = cos a F_z + sin a F_x,
    F_x' = -sin a F_z + cos a F_x; T_y, about the axis of the turn, is unchanged."""
    if angle_rad == 0.0:
        return None
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def contact_wrench_map(X_JcT: RigidTransform) -> np.ndarray:
    """The 3x6 matrix that maps the sensor joint's reaction, as SpatialForce coefficients
    [tau; f] (the force of the parent on the child at the joint's child frame Jc, expressed
    in Jc), to [F_z, F_x, T_y] in the tool-contact frame T at ``X_JcT``: the force shifted
    to T (tau_T = tau - p_JcT x f) and expressed in T."""
    R_TJc = X_JcT.rotation().inverse().matrix()
    p = X_JcT.translation()
    cross = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])  # p x
    return np.array([np.r_[np.zeros(3), R_TJc[2]],
                     np.r_[np.zeros(3), R_TJc[0]],
                     np.r_[R_TJc[1], -R_TJc[1] @ cross]])


def contact_wrench_map6(X_JcT: RigidTransform) -> np.ndarray:
    """The 6x6 matrix of the spatial station's sensor: the sensor joint's reaction, as
    SpatialForce coefficients [tau; f] at its child frame Jc (expressed in Jc), to the
    wrench [F_x, F_y, F_z, T_x, T_y, T_z] at the tool-contact frame T's origin, expressed in
    T (``contact_wrench_map``'s rows 0-2 are this one's F_z, F_x, T_y)."""
    R_TJc = X_JcT.rotation().inverse().matrix()
    p = X_JcT.translation()
    cross = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])  # p x
    return np.block([[np.zeros((3, 3)), R_TJc], [R_TJc, -R_TJc @ cross]])


class StationSensors(LeafSystem):
    """What the station measures, sampled at the start of each period.

    Joint encoders, every ``encoder_period_s``: input ``joint_state`` = [q, v] (rad, rad/s)
    of whatever the sensor sits on (the plant's arm state, link side, or the servo's
    ``desired_state``, motor side), rounded to ``encoder_resolution_rad`` (per joint);
    output ``joint_position_measured`` (rad).

    The ATI Mini45 at the weld between the arm's sensor body and the tool, every
    ``sensor_period_s``: inputs ``reaction_forces`` (the plant's; the sensor joint is
    ``sensor_joint_index``, its child frame Jc, the tool-contact frame at ``X_JcT``) and
    ``noise`` (3 standard normal samples).  The reaction is w = [F_z, F_x, T_y] (N, N, N m),
    the force and moment the tool applies to the workpiece (F_z > 0 pushing into it).  The
    sensor reads r = (I + E) M w + sigma * noise: its mounting M (``mounting``, m x m, the
    channels of its own axes against the tool's, ``sensor_mounting_map``; None: aligned), its
    calibration error E (``calibration_error``, 3x3) and white noise of standard deviation
    sigma = ``resolution`` per channel.  The reading saturates at the sensor's calibrated range ``full_scale`` (per
    channel, N and N m; None: no saturation): r is clipped to +-full scale, and the output
    ``wrench_saturated`` is 1 on each channel whose reading was at its full scale in the last
    sample (0 elsewhere); the run's ``SafetyStop`` stops on it.  The range is of the raw
    reading, before the tare: the tool's weight and any preload take part of it.
    Until ``tare_time_s`` the sensor tares: the offset follows its own noisy
    reading r (tool weight, any preload, the calibration error on them and that sample's
    noise); after, the offset is frozen and the sensor's own offset drifts at
    ``drift_per_s`` (N/s, N/s, N m/s).  Outputs ``wrench_measured`` = r - offset +
    drift (t - tare) and ``wrench_true`` = w - w(tare) (for evaluation only).

    With equal periods, one update does both.

    ``wrench_map`` (m x 6, default ``contact_wrench_map(X_JcT)``, m = 3) chooses the
    channels: the spatial station passes ``contact_wrench_map6(X_JcT)`` for the six-axis
    [F_x, F_y, F_z, T_x, T_y, T_z]; ``noise``, ``resolution``, ``drift_per_s``,
    ``full_scale`` and the m x m ``calibration_error`` then have m channels.

    .. pydrake_system::

        name: StationSensors
        input_ports:
        - joint_state
        - reaction_forces
        - noise
        output_ports:
        - joint_position_measured
        - wrench_measured
        - wrench_true
        - wrench_saturated
    """

    def __init__(self, initial_position, encoder_resolution_rad, encoder_period_s: float,
                 sensor_joint_index: int, X_JcT: RigidTransform, resolution,
                 sensor_period_s: float, tare_time_s: float, drift_per_s=(0.0, 0.0, 0.0),
                 calibration_error=None, wrench_map=None, full_scale=None, mounting=None):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._n = n = len(q0)
        self._resolution = np.broadcast_to(
            np.asarray(encoder_resolution_rad, dtype=float), (n,)).copy()
        self._all_rounded = bool(np.all(self._resolution > 0))
        self._joint_index = int(sensor_joint_index)
        self._wrench_map = contact_wrench_map(X_JcT) if wrench_map is None \
            else np.asarray(wrench_map, dtype=float)
        m = len(self._wrench_map)
        error = np.zeros((m, m)) if calibration_error is None else np.asarray(calibration_error)
        mounted = self._wrench_map if mounting is None else np.asarray(mounting) @ self._wrench_map
        # One product gives both: rows 0-2 the true wrench, rows 3-5 the sensor's reading.
        self._maps = np.vstack([self._wrench_map, (np.eye(m) + error) @ mounted])
        self._m = m
        self._noise_std = np.asarray(resolution, dtype=float)
        self._tare_time = float(tare_time_s)
        self._drift = np.asarray(drift_per_s, dtype=float)
        self._full_scale = np.full(m, np.inf) if full_scale is None \
            else np.broadcast_to(np.asarray(full_scale, dtype=float), (m,)).copy()
        self._joint_state = self.DeclareVectorInputPort("joint_state", 2 * n)
        self._reactions = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._noise = self.DeclareVectorInputPort("noise", m)
        self._joints = self.DeclareDiscreteState(quantize(q0, self._resolution))
        self._true = self.DeclareDiscreteState(m)
        self._measured = self.DeclareDiscreteState(m)
        self._offset = self.DeclareDiscreteState(m)
        self._true_offset = self.DeclareDiscreteState(m)
        self._saturated = self.DeclareDiscreteState(m)
        if abs(encoder_period_s - sensor_period_s) < 1e-12:
            self.DeclarePeriodicDiscreteUpdateEvent(encoder_period_s, 0.0, self._update_all)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(encoder_period_s, 0.0, self._update_encoders)
            self.DeclarePeriodicDiscreteUpdateEvent(sensor_period_s, 0.0, self._update_wrench)
        self.DeclareStateOutputPort("joint_position_measured", self._joints)
        self.DeclareStateOutputPort("wrench_measured", self._measured)
        self.DeclareStateOutputPort("wrench_true", self._true)
        self.DeclareStateOutputPort("wrench_saturated", self._saturated)

    @property
    def full_scale(self) -> np.ndarray:
        """The sensor's range per channel (N, N m; inf: none)."""
        return self._full_scale.copy()

    def _update_all(self, context, discrete_state):
        self._update_encoders(context, discrete_state)
        self._update_wrench(context, discrete_state)

    def _update_encoders(self, context, discrete_state):
        q = self._joint_state.Eval(context)[: self._n]
        r = self._resolution
        discrete_state.set_value(self._joints, np.rint(q / r) * r if self._all_rounded
                                 else quantize(q, r))

    def _update_wrench(self, context, discrete_state):
        both = self._maps @ self._reactions.Eval(context)[self._joint_index].get_coeffs()
        w = both[:self._m]
        reading = both[self._m:] + self._noise_std * self._noise.Eval(context)
        fs = self._full_scale
        saturated = np.abs(reading) >= fs
        if saturated.any():
            reading = np.clip(reading, -fs, fs)
        discrete_state.set_value(self._saturated, saturated.astype(float))
        t = context.get_time()
        if t <= self._tare_time + 1e-12:
            offset, true_offset = reading, w
            discrete_state.set_value(self._offset, offset)
            discrete_state.set_value(self._true_offset, true_offset)
        else:
            # Read from ``discrete_state``: Drake fills it with the context's state first.
            offset = discrete_state.get_value(self._offset)
            true_offset = discrete_state.get_value(self._true_offset)
        drift = self._drift * max(t - self._tare_time, 0.0)
        discrete_state.set_value(self._true, w - true_offset)
        discrete_state.set_value(self._measured, reading - offset + drift)


class StationObserver(LeafSystem):
    """Kinematic read-outs for evaluation and plots (never for controllers), computed only
    when something evaluates them (no events: the closed loop never pays for them).

    Input ``body_poses`` (the plant's).  Outputs ``tool_pose`` = [x, z, pitch] of the tool
    tip (body ``tool_body_index``, frame ``X_BT``) in the world (m, m, rad; pitch 0 = tool
    axis along +x) and ``beam_deflection`` = [normal, axial, rotation] of the guide frame
    (body ``guide_body_index``, frame ``X_BG``) from its unloaded pose ``X_WG_rest`` (m along
    world x, m along world z, rad about world y).

    .. pydrake_system::

        name: StationObserver
        input_ports:
        - body_poses
        output_ports:
        - tool_pose
        - beam_deflection
    """

    def __init__(self, tool_body_index: int, X_BT: RigidTransform, guide_body_index: int,
                 X_BG: RigidTransform, X_WG_rest: RigidTransform):
        super().__init__()
        self._tool = (int(tool_body_index), X_BT)
        self._guide = (int(guide_body_index), X_BG)
        self._rest = tool_pose_from_transform(X_WG_rest)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("tool_pose", 3, self._calc_tool)
        self.DeclareVectorOutputPort("beam_deflection", 3, self._calc_deflection)

    def _pose(self, context, which):
        index, X_BF = which
        return tool_pose_from_transform(self._poses.Eval(context)[index] @ X_BF)

    def _calc_tool(self, context, output):
        output.SetFromVector(self._pose(context, self._tool))

    def _calc_deflection(self, context, output):
        output.SetFromVector(self._pose(context, self._guide) - self._rest)


class SpatialObserver(LeafSystem):
    """``tool_pose`` [x, y, z, roll, pitch, yaw] of the tool-contact frame and
    ``beam_deflection`` [d; rotation vector] of the workpiece's contact frame from its rest
    pose, in that rest frame; evaluated only on demand.

    .. pydrake_system::

        name: SpatialObserver
        input_ports:
        - body_poses
        output_ports:
        - tool_pose
        - beam_deflection
    """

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


class WrenchArrow(LeafSystem):
    """Draws the measured normal and shear force as arrows at the tool tip in Meshcat
    (``scale_m_per_N`` of length per newton), recorded when Meshcat is recording.

    Inputs ``tool_pose`` ([x, z, pitch]) and ``wrench`` ([F_z, F_x, T_y]).

    .. pydrake_system::

        name: WrenchArrow
        input_ports:
        - tool_pose
        - wrench
    """

    def __init__(self, meshcat: Meshcat, period_s: float = 1 / 32, scale_m_per_N: float = 0.01,
                 path: str = "/drake/wrench"):
        super().__init__()
        self._meshcat = meshcat
        self._scale = scale_m_per_N
        self._path = path
        self._pose = self.DeclareVectorInputPort("tool_pose", 3)
        self._wrench = self.DeclareVectorInputPort("wrench", 3)
        for name, color in (("normal", Rgba(0.9, 0.1, 0.1, 1)), ("shear", Rgba(0.1, 0.7, 0.1, 1))):
            # {name}: at the tool tip; {name}/shift: moves the arrow's centre out by half its
            # length; {name}/shift/arrow: a unit-length cylinder along z, scaled per frame.
            meshcat.SetObject(f"{path}/{name}/shift/arrow", Cylinder(0.003, 1.0), color)
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish)

    def _publish(self, context):
        x, z, pitch = self._pose.Eval(context)
        f_z, f_x, _ = self._wrench.Eval(context)
        t = context.get_time()
        # Tool frame T in the world: R_y(pitch + pi/2); its z is the tool axis, its x the shear axis.
        R_WT = RotationMatrix.MakeYRotation(pitch + np.pi / 2)
        arrows = {"normal": (R_WT, f_z),
                  "shear": (R_WT @ RotationMatrix.MakeYRotation(-np.pi / 2), f_x)}
        for name, (R, force) in arrows.items():
            length = max(abs(force) * self._scale, 1e-4)
            flip = RotationMatrix.MakeXRotation(np.pi) if force < 0 else RotationMatrix()
            X = RigidTransform(R @ flip, [x, 0.0, z])
            self._meshcat.SetTransform(f"{self._path}/{name}", X, t)
            self._meshcat.SetTransform(f"{self._path}/{name}/shift",
                                       RigidTransform([0, 0, length / 2]), t)
            self._meshcat.SetProperty(f"{self._path}/{name}/shift/arrow", "scale",
                                      [1.0, 1.0, length], t)

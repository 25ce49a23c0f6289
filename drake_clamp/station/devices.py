"""The robot's and the sensor's real limits, each a LeafSystem of the station.

Every system here is discrete: it samples its inputs in a periodic update and publishes from
its state, so none has direct feedthrough except ``StationObserver`` (pure kinematics, for
evaluation and plots).  All state lives in the Context.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_clamp.station.arm import tool_pose_from_transform


class MinimumMoveDeadband(LeafSystem):
    """The minimum achievable joint move (thesis appendix B).

    Every ``period_s`` each joint's held set-point takes the commanded angle only when the
    command differs from it by at least ``min_move_rad``; a smaller change produces no
    motion; ``min_move_rad`` is one value or one per joint.  Input ``joint_position_command``
    (rad); output ``joint_position_setpoint`` (rad), ``initial_position`` (rad) at
    construction.
    """

    def __init__(self, min_move_rad, period_s: float, initial_position):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._min_move = np.broadcast_to(np.asarray(min_move_rad, dtype=float), q0.shape).copy()
        self._command = self.DeclareVectorInputPort("joint_position_command", len(q0))
        self._held = self.DeclareDiscreteState(q0)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_setpoint", self._held)

    def _update(self, context, discrete_state):
        held = context.get_discrete_state(self._held).get_value()
        command = self._command.Eval(context)
        # A tiny tolerance so that a command of exactly min_move (in floating point) moves.
        move = np.abs(command - held) >= self._min_move - 1e-12
        discrete_state.set_value(self._held, np.where(move, command, held))


class CommandDelay(LeafSystem):
    """The command's transport latency: ``latency_steps`` (>= 1) command periods.

    Every ``period_s`` the input is sampled into a buffer of ``latency_steps`` samples and the
    output is the oldest sample, so a device that reads the output in its own update of the
    same period gets the command of ``latency_steps`` periods before (as Drake's
    ``DiscreteTimeDelay`` with ``latency_steps - 1`` steps, whose buffer holds one sample more
    than its steps).  The buffer starts full of ``initial_value`` (the hold command).  Input
    ``command``, output ``delayed_command``, both of ``len(initial_value)``."""

    def __init__(self, period_s: float, latency_steps: int, initial_value):
        super().__init__()
        if latency_steps < 1:
            raise ValueError(f"latency_steps must be >= 1 (got {latency_steps})")
        initial = np.asarray(initial_value, dtype=float)
        self._n = n = len(initial)
        self._input = self.DeclareVectorInputPort("command", n)
        self._buffer = self.DeclareDiscreteState(np.tile(initial, latency_steps))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("delayed_command", n, self._calc_output,
                                     {self.xd_ticket()})

    def _update(self, context, discrete_state):
        buffer = context.get_discrete_state(self._buffer).get_value()
        discrete_state.set_value(self._buffer, np.concatenate(
            [buffer[self._n:], self._input.Eval(context)]))

    def _calc_output(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._buffer).get_value()[: self._n])


def lag_factor(time_constant_s, period_s: float) -> np.ndarray:
    """The exact discrete first-order lag over one period: 1 - exp(-dt / tau); 1 for tau = 0."""
    tau = np.asarray(time_constant_s, dtype=float)
    return np.where(tau > 0, -np.expm1(-period_s / np.maximum(tau, 1e-300)), 1.0)


class _ServoMotor(LeafSystem):
    """What both arm interfaces share: a reference motion (the interface's own, in the
    ``reference`` state) that the motor follows through a first-order lag of time constant
    ``velocity_time_constant_s`` per joint (the servo's velocity-tracking dynamics).  The
    motor state [q_motor, v_motor] is the PD set-point of the series-elastic joints, output
    ``desired_state``.  Units rad, rad/s."""

    def __init__(self, reference_size: int, velocity_time_constant_s, period_s: float,
                 initial_position):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._n = len(q0)
        self._dt = float(period_s)
        self._alpha = lag_factor(velocity_time_constant_s, period_s)
        self._reference = self.DeclareDiscreteState(
            np.concatenate([q0, np.zeros(reference_size - self._n)]))
        self._motor = self.DeclareDiscreteState(np.concatenate([q0, np.zeros(self._n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("desired_state", self._motor)

    def _next_reference(self, context, reference: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _update(self, context, discrete_state):
        reference = self._next_reference(
            context, context.get_discrete_state(self._reference).get_value())
        q_motor = context.get_discrete_state(self._motor).get_value()[: self._n]
        q_new = q_motor + self._alpha * (reference[: self._n] - q_motor)
        discrete_state.set_value(self._reference, reference)
        discrete_state.set_value(self._motor, np.concatenate([q_new, (q_new - q_motor) / self._dt]))


def synchronized_move_time(distance, velocity_limit, acceleration_limit) -> np.ndarray:
    """Rest-to-rest time (s) of a trapezoidal (or, for short moves, triangular) move of
    ``distance`` (rad, >= 0) under the velocity and acceleration limits."""
    d = np.asarray(distance, dtype=float)
    v, a = np.asarray(velocity_limit, dtype=float), float(acceleration_limit)
    return np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))


class JointRateLimiter(_ServoMotor):
    """The position interface's trajectory generator: the reference moves towards the held
    set-point within the joint velocity limits (rad/s) and the acceleration limit (rad/s^2),
    one step every ``period_s``, a trapezoidal (or, for short moves, triangular) velocity
    profile that brakes in time to stop at the set-point.  Joints move synchronized: each
    joint's limits are scaled so that it takes as long as the slowest joint of the move
    (velocity by s, acceleration by s^2, s = its own time over the slowest's), so all start
    and stop together, on a straight line in joint space.

    Input ``joint_position_setpoint`` (rad); output ``desired_state`` = [q_motor, v_motor].
    """

    def __init__(self, velocity_limit_rad_per_s, acceleration_limit_rad_per_s2: float,
                 velocity_time_constant_s, period_s: float, initial_position):
        self._limit = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._accel = float(acceleration_limit_rad_per_s2)
        super().__init__(2 * len(self._limit), velocity_time_constant_s, period_s,
                         initial_position)
        self._setpoint = self.DeclareVectorInputPort("joint_position_setpoint", self._n)

    def _next_reference(self, context, reference):
        n, dt = self._n, self._dt
        q, v = reference[:n], reference[n:]
        error = self._setpoint.Eval(context) - q
        times = synchronized_move_time(np.abs(error), self._limit, self._accel)
        slowest = times.max()
        scale = times / slowest if slowest > 0 else np.ones(n)
        limit = self._limit * scale
        a = np.maximum(self._accel * scale**2, 1e-12)
        # The fastest speed from which the joint can still brake to a stop at the set-point,
        # braking by a * dt each period: v with v dt + (v - a dt) dt + ... = |error|.
        brake = a * dt / 2
        stoppable = np.sign(error) * (np.sqrt(2 * a * np.abs(error) + brake**2) - brake)
        v_new = np.clip(np.clip(stoppable, -limit, limit), v - a * dt, v + a * dt)
        arrive = np.abs(v_new * dt) >= np.abs(error)  # reaches the set-point this step
        q_new = np.where(arrive, q + error, q + v_new * dt)
        v_new = np.where(arrive, 0.0, v_new)
        return np.concatenate([q_new, v_new])


class JointVelocityIntegrator(_ServoMotor):
    """The arm's joint-velocity interface (thesis 3.1.4 replays "by commanding the robot to
    move with the prescribed joint velocities"): the reference integrates the commanded
    velocity, clipped to the joint velocity limits, every ``period_s``.  A velocity command
    moves the joint smoothly, so the position interface's minimum-move deadband does not
    apply here (appendix B measured it for position commands).

    Input ``joint_velocity_command`` (rad/s); output ``desired_state`` = [q_motor, v_motor].
    """

    def __init__(self, velocity_limit_rad_per_s, velocity_time_constant_s, period_s: float,
                 initial_position):
        self._limit = np.asarray(velocity_limit_rad_per_s, dtype=float)
        super().__init__(len(self._limit), velocity_time_constant_s, period_s, initial_position)
        self._velocity = self.DeclareVectorInputPort("joint_velocity_command", self._n)

    def _next_reference(self, context, reference):
        v = np.clip(self._velocity.Eval(context), -self._limit, self._limit)
        return reference + v * self._dt


class JointEncoder(LeafSystem):
    """Joint encoders: sample joint angles every ``period_s`` and round them to
    ``resolution_rad`` (0 = no rounding).  Input ``state`` = [q, v] (rad, rad/s) of whatever
    the sensor sits on: the link side (the plant's arm state) or the motor side (the servo's
    ``desired_state``); output ``joint_position_measured`` (rad), ``initial_position`` at
    construction."""

    def __init__(self, resolution_rad: float, period_s: float, initial_position):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._n = num_joints = len(q0)
        self._resolution = float(resolution_rad)
        self._state = self.DeclareVectorInputPort("state", 2 * num_joints)
        self._reading = self.DeclareDiscreteState(self.quantize(q0))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_measured", self._reading)

    def quantize(self, q):
        q = np.asarray(q, dtype=float)
        return np.round(q / self._resolution) * self._resolution if self._resolution > 0 else q

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._reading,
                                 self.quantize(self._state.Eval(context)[: self._n]))


def wrench_noise_std(accuracy_95_fraction, resolution, reading) -> np.ndarray:
    """Per-channel standard deviation of the F/T noise at ``reading`` = [F_z, F_x, T_y]:
    sqrt((a |w| / 1.96)^2 + (r / sqrt(12))^2) (see ``SensorConfig``)."""
    a = np.asarray(accuracy_95_fraction, dtype=float)
    r = np.asarray(resolution, dtype=float)
    return np.hypot(a * np.abs(reading) / 1.96, r / np.sqrt(12.0))


class ForceTorqueSensor(LeafSystem):
    """The ATI Mini45 at the weld between the arm's sensor body and the tool.

    Inputs: ``reaction_forces`` (the plant's, one SpatialForce per joint: the force of the
    parent on the child body at the joint's child frame Jc, expressed in Jc) and ``noise``
    (3 standard normal samples).  The sensor joint's reaction is shifted to the tool-contact
    frame T (thesis Fig. 3.2) and reported as w = [F_z, F_x, T_y] (N, N, N m): the force
    and moment the tool applies to the workpiece, F_z > 0 when pushing into it.

    Until ``tare_time_s`` the sensor tares: the offset follows the noise-free reading (tool
    weight and any preload), and it is frozen after; from then on the sensor's own offset
    drifts at ``drift_per_s`` (N/s, N/s, N m/s).  Outputs, every ``period_s``:
    ``wrench_measured`` = w - offset + drift (t - tare) + sigma(w - offset) * noise, and
    ``wrench_true`` = w - offset without drift or noise (for evaluation only).
    """

    def __init__(self, joint_index: int, X_JcT: RigidTransform, accuracy_95_fraction,
                 resolution, period_s: float, tare_time_s: float, drift_per_s=(0.0, 0.0, 0.0)):
        super().__init__()
        self._drift = np.asarray(drift_per_s, dtype=float)
        self._joint_index = int(joint_index)
        self._p_JcT_Jc = X_JcT.translation().copy()
        self._R_TJc = X_JcT.rotation().inverse()
        self._accuracy = np.asarray(accuracy_95_fraction, dtype=float)
        self._resolution = np.asarray(resolution, dtype=float)
        self._tare_time = float(tare_time_s)
        self._reactions = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._noise = self.DeclareVectorInputPort("noise", 3)
        # state: [true (3), measured (3), offset (3)]
        self._state = self.DeclareDiscreteState(9)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("wrench_measured", 3, self._output(3))
        self.DeclareVectorOutputPort("wrench_true", 3, self._output(0))

    def contact_wrench(self, F_Jc_Jc: SpatialForce) -> np.ndarray:
        """[F_z, F_x, T_y] in the tool-contact frame from the sensor joint's reaction."""
        F_T_T = F_Jc_Jc.Shift(self._p_JcT_Jc).Rotate(self._R_TJc)
        f, tau = F_T_T.translational(), F_T_T.rotational()
        return np.array([f[2], f[0], tau[1]])

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._state).get_value()
        raw = self.contact_wrench(self._reactions.Eval(context)[self._joint_index])
        t = context.get_time()
        offset = raw if t <= self._tare_time + 1e-12 else state[6:]
        true = raw - offset
        std = wrench_noise_std(self._accuracy, self._resolution, true)
        drift = self._drift * max(t - self._tare_time, 0.0)
        measured = true + drift + std * self._noise.Eval(context)
        discrete_state.set_value(self._state, np.concatenate([true, measured, offset]))

    def _output(self, start):
        def calc(context, output: BasicVector):
            output.SetFromVector(context.get_discrete_state(self._state).get_value()[start:start + 3])
        return calc


class StationObserver(LeafSystem):
    """Kinematic read-outs for evaluation and plots (never for controllers).

    Input ``body_poses`` (the plant's).  Outputs ``tool_pose`` = [x, z, pitch] of the tool
    tip in the world (m, m, rad; pitch 0 = tool axis along +x) and ``beam_deflection`` =
    [normal, axial, rotation] of the guide frame from its unloaded pose (m along world x,
    m along world z, rad about world y).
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


class WrenchArrow(LeafSystem):
    """Draws the measured normal and shear force as arrows at the tool tip in Meshcat
    (``scale_m_per_N`` of length per newton), recorded when Meshcat is recording.

    Inputs ``tool_pose`` ([x, z, pitch]) and ``wrench`` ([F_z, F_x, T_y])."""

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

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
    motion.  Input ``joint_position_command`` (rad); output ``joint_position_setpoint`` (rad).
    """

    def __init__(self, num_joints: int, min_move_rad: float, period_s: float):
        super().__init__()
        self._min_move = float(min_move_rad)
        self._command = self.DeclareVectorInputPort("joint_position_command", num_joints)
        self._held = self.DeclareDiscreteState(num_joints)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_setpoint", self._held)

    def _update(self, context, discrete_state):
        held = context.get_discrete_state(self._held).get_value()
        command = self._command.Eval(context)
        # A tiny tolerance so that a command of exactly min_move (in floating point) moves.
        move = np.abs(command - held) >= self._min_move - 1e-12
        discrete_state.set_value(self._held, np.where(move, command, held))


class JointRateLimiter(LeafSystem):
    """The servo's motor side: moves towards the set-point within the joint velocity limits
    (rad/s) and acceleration limit (rad/s^2), one step every ``period_s``: a trapezoidal
    (or, for short moves, triangular) velocity profile that brakes in time to stop at the
    set-point.

    Input ``joint_position_setpoint`` (rad); output ``desired_state`` = [q_motor, v_motor],
    the PD set-point of the series-elastic joints.
    """

    def __init__(self, velocity_limit_rad_per_s, acceleration_limit_rad_per_s2: float,
                 period_s: float):
        super().__init__()
        self._limit = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._accel = float(acceleration_limit_rad_per_s2)
        self._dt = float(period_s)
        n = len(self._limit)
        self._n = n
        self._setpoint = self.DeclareVectorInputPort("joint_position_setpoint", n)
        self._motor = self.DeclareDiscreteState(2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("desired_state", self._motor)

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._motor).get_value()
        q, v = state[: self._n], state[self._n:]
        dt, a = self._dt, self._accel
        error = self._setpoint.Eval(context) - q
        # The fastest speed from which the joint can still brake to a stop at the set-point,
        # braking by a * dt each period: v with v dt + (v - a dt) dt + ... = |error|.
        brake = a * dt / 2
        stoppable = np.sign(error) * (np.sqrt(2 * a * np.abs(error) + brake**2) - brake)
        v_new = np.clip(np.clip(stoppable, -self._limit, self._limit), v - a * dt, v + a * dt)
        arrive = np.abs(v_new * dt) >= np.abs(error)  # reaches the set-point this step
        q_new = np.where(arrive, q + error, q + v_new * dt)
        v_new = np.where(arrive, 0.0, v_new)
        discrete_state.set_value(self._motor, np.concatenate([q_new, v_new]))


class JointVelocityIntegrator(LeafSystem):
    """The arm's joint-velocity interface (thesis 3.1.4 replays "by commanding the robot to
    move with the prescribed joint velocities"): the motor side integrates the commanded
    velocity, clipped to the joint velocity limits, every ``period_s``.  A velocity command
    moves the joint smoothly, so the position interface's minimum-move deadband does not
    apply here (appendix B measured it for position commands).

    Input ``joint_velocity_command`` (rad/s); output ``desired_state`` = [q_motor, v_motor].
    """

    def __init__(self, velocity_limit_rad_per_s, period_s: float):
        super().__init__()
        self._limit = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._dt = float(period_s)
        n = len(self._limit)
        self._n = n
        self._velocity = self.DeclareVectorInputPort("joint_velocity_command", n)
        self._motor = self.DeclareDiscreteState(2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("desired_state", self._motor)

    def _update(self, context, discrete_state):
        q = context.get_discrete_state(self._motor).get_value()[: self._n]
        v = np.clip(self._velocity.Eval(context), -self._limit, self._limit)
        discrete_state.set_value(self._motor, np.concatenate([q + v * self._dt, v]))


class JointEncoder(LeafSystem):
    """Joint encoders: sample the link-side joint angles every ``period_s`` and round them
    to ``resolution_rad`` (0 = no rounding).  Input ``state`` = [q, v] of the arm; output
    ``joint_position_measured`` (rad)."""

    def __init__(self, num_joints: int, resolution_rad: float, period_s: float):
        super().__init__()
        self._n = num_joints
        self._resolution = float(resolution_rad)
        self._state = self.DeclareVectorInputPort("state", 2 * num_joints)
        self._reading = self.DeclareDiscreteState(num_joints)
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
    weight and any preload), and it is frozen after.  Outputs, every ``period_s``:
    ``wrench_measured`` = w - offset + sigma(w - offset) * noise, and ``wrench_true`` =
    w - offset without noise (for evaluation only).
    """

    def __init__(self, joint_index: int, X_JcT: RigidTransform, accuracy_95_fraction,
                 resolution, period_s: float, tare_time_s: float):
        super().__init__()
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
        offset = raw if context.get_time() <= self._tare_time + 1e-12 else state[6:]
        true = raw - offset
        std = wrench_noise_std(self._accuracy, self._resolution, true)
        measured = true + std * self._noise.Eval(context)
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

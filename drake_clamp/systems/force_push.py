"""A minimal closed-loop controller: push along the tool axis until F_z reaches a target.

Every command period it reads the measured joint angles and wrench, and moves the tool along
its own axis by dz = clip(gain (F_target - F_z), -max_step, max_step) through the arm's
Jacobian at the measured angles (thesis Eq. 4.3).  No shear or torque correction: it is the
benchmark's Python controller in the loop and a template for the thesis's controllers.

On the planar station (three joints) the wrench is [F_z, F_x, T_y] and the Jacobian's rows
[normal, shear, pitch]; on the spatial station (six joints) the wrench is [F_x, F_y, F_z,
T_x, T_y, T_z] and the rows [v_x, v_y, v_z, w_x, w_y, w_z] of the tool-contact frame, so F_z
and the tool's axis are index 2 there (``NORMAL_AXIS``).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.station.arm import ArmKinematics
from drake_clamp.systems.step_machine import connect_to_station


# Per number of joints: the index of F_z in the wrench and of the tool's axis in the
# Jacobian's rows (planar [F_z, F_x, T_y]; spatial [F_x, F_y, F_z, T_x, T_y, T_z]).
NORMAL_AXIS = {3: 0, 6: 2}


class NormalForcePush(LeafSystem):
    """Inputs ``joint_position_measured`` (rad) and ``wrench_measured`` ([F_z, F_x, T_y] for
    three joints, [F_x, F_y, F_z, T_x, T_y, T_z] for six); output ``joint_position_command``
    (rad), from state, ``initial_position`` (rad, three or six joints) until ``start_s`` (s).

    .. pydrake_system::

        name: NormalForcePush
        input_ports:
        - joint_position_measured
        - wrench_measured
        output_ports:
        - joint_position_command
    """

    def __init__(self, kinematics: ArmKinematics, target_N: float, period_s: float,
                 start_s: float, initial_position, gain_m_per_N: float = 2e-4,
                 max_step_m: float = 5e-4):
        super().__init__()
        self._kinematics = kinematics
        self._target = float(target_N)
        self._start = float(start_s)
        self._gain = float(gain_m_per_N)
        self._max_step = float(max_step_m)
        initial_position = np.asarray(initial_position, dtype=float)
        joints = len(initial_position)
        if joints not in NORMAL_AXIS:
            raise ValueError(f"NormalForcePush drives three or six joints, not {joints}")
        self._axis = NORMAL_AXIS[joints]
        self._step = np.zeros(joints)
        self._q = self.DeclareVectorInputPort("joint_position_measured", joints)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", 3 if joints == 3 else 6)
        self._command = self.DeclareDiscreteState(initial_position)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_command", self._command)

    def _update(self, context, discrete_state):
        if context.get_time() < self._start:
            return
        f_z = float(self._wrench.Eval(context)[self._axis])
        dz = min(max(self._gain * (self._target - f_z), -self._max_step), self._max_step)
        J = self._kinematics.jacobian(self._q.Eval(context))
        step = self._step.copy()
        step[self._axis] = dz
        # ``discrete_state`` holds the current command (Drake fills it before the update).
        command = discrete_state.get_value(self._command)
        discrete_state.set_value(self._command, command + np.linalg.solve(J, step))


def add_force_push(builder, station, target_N: float, start_s: float,
                   gain_m_per_N: float = 2e-4) -> NormalForcePush:
    """Adds a ``NormalForcePush`` to ``target_N`` (N) from ``start_s`` (s), named
    ``controller``, to ``builder`` and wires it to ``station`` (a ``ClampStation`` or a
    ``SpatialStation`` on the position interface, already in the builder); it starts from
    the station's seat; ``gain_m_per_N`` is ``NormalForcePush``'s."""
    controller = builder.AddNamedSystem("controller", NormalForcePush(
        station.kinematics, target_N, station.config.arm.command_period_s, start_s=start_s,
        initial_position=station.initial_joint_angles, gain_m_per_N=gain_m_per_N))
    connect_to_station(builder, station, controller)
    return controller

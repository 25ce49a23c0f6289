"""The heuristics-based controlled interaction (thesis Algorithms 1 and 2).

A step machine that runs once per command period on the station's measurements:

1. wait for ``start_s`` (the sensor's tare), record the initial point;
2. after each move, wait until the move has travelled (at the joint speed limits) and the
   station has settled (``settle_s``), then record the measured F_z, F_x, T_y and joint
   angles, and decide the next move:
   * in the shear loop (Alg. 2 lines 19-22) while |F_x| > threshold: shear correction
     dx = -sign(F_x) mu (Eq. 4.2);
   * else, while |T_y| > threshold: torque correction dtheta_y = -sign(T_y) eps (Eq. 4.1);
   * else, if |F_x| > threshold: enter the shear loop;
   * else the point is accepted (a red point of Fig. 3.3): stop if F_z has reached the
     target, otherwise move forward dz along the tool axis;
3. every move is dTheta = J(theta_measured)^-1 dP (Eq. 4.3), dP = [dz, dx, dtheta_y] in
   the tool frame, added to the commanded angles.  J comes from the arm's kinematics at the
   measured angles, as the robot's API gives it: the only model the algorithm uses.

Safety stop: if F_z, |F_x| or |T_y| passes its safety limit (``SafetyConfig``) in any period,
the controller holds its command and fails; the run's shared ``SafetyStop`` (the same test,
``systems.safety``) ends the simulation at that sample.  All state (phase, loop,
counters, timer, commanded angles, the last recorded point) lives in the Context's discrete
state, named (``HeuristicInteractionController.State``) and initialized at construction.  The
output port ``record`` publishes the last recorded point; a logger on it at the command
period holds the interaction log (``records_from_samples`` turns its samples into rows).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from pydrake.common.containers import namedview

from drake_clamp.learning.record import Failure, Phase, StepKind, make_record
from drake_clamp.scenario import HeuristicConfig, SafetyConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.systems.step_machine import (MACHINE_FIELDS, InteractionHandles,
                                             StepMachineController, connect_to_station)


class Loop(IntEnum):
    """Which correction loop of Algorithm 2 the heuristic is in."""

    TORQUE = 0
    SHEAR = 1  # lines 19-22: shear corrections while |F_x| is over its threshold


class HeuristicInteractionController(StepMachineController):
    """Inputs ``joint_position_measured`` (rad) and ``wrench_measured`` ([F_z, F_x, T_y] in
    N, N, N m); outputs ``joint_position_command`` (rad, from ``initial_position``) and
    ``record``, from state.  ``velocity_limit_rad_per_s``: the joint speed limits (rad/s)
    that time each move.

    ``State``: the base's fields, then ``loop`` (Loop), ``steps``, ``increments`` and
    ``corrections`` (counts).

    .. pydrake_system::

        name: HeuristicInteractionController
        input_ports:
        - joint_position_measured
        - wrench_measured
        output_ports:
        - joint_position_command
        - record
    """

    State = namedview("HeuristicState",
                      MACHINE_FIELDS + ("loop", "steps", "increments", "corrections"))

    def __init__(self, kinematics: ArmKinematics, config: HeuristicConfig, safety: SafetyConfig,
                 velocity_limit_rad_per_s, period_s: float, initial_position):
        self._kinematics = kinematics
        self._limits = np.asarray(velocity_limit_rad_per_s, dtype=float)
        super().__init__(config, safety, period_s, initial_position)

    def counters(self, context) -> dict:
        s = self.state(context)
        return {"iterations": int(s.steps), "increments": int(s.increments),
                "corrections": int(s.corrections), **self._counters(s)}

    # ---- the step machine --------------------------------------------------------------
    def _step(self, context, w, s, q_cmd, record, discrete_state):
        t = context.get_time()
        c = self._config
        q = self._q_in.Eval(context)
        within = abs(w[2]) <= c.torque_threshold_Nm and abs(w[1]) <= c.shear_threshold_N
        record[:] = make_record(t, StepKind(int(s.kind)), within, w, q, q_cmd)
        self._decide(t, w, q, s, q_cmd)

    def _decide(self, t, w, q, s, q_cmd):
        c = self._config
        f_z, f_x, t_y = w
        if s.steps >= c.max_steps:
            self._fail(s, Failure.NO_CONVERGENCE)
            return
        shear = [0.0, -np.sign(f_x) * c.correction_distance_m, 0.0]
        if s.loop == Loop.SHEAR and abs(f_x) > c.shear_threshold_N:
            move, kind = shear, StepKind.SHEAR_CORRECTION
        else:
            s.loop = Loop.TORQUE
            if abs(t_y) > c.torque_threshold_Nm:
                move, kind = [0.0, 0.0, -np.sign(t_y) * c.correction_angle_rad], \
                    StepKind.TORQUE_CORRECTION
            elif abs(f_x) > c.shear_threshold_N:
                s.loop = Loop.SHEAR
                move, kind = shear, StepKind.SHEAR_CORRECTION
            elif f_z >= c.target_normal_force_N:
                s.phase = Phase.DONE
                return
            else:
                move, kind = [c.increment_m, 0.0, 0.0], StepKind.INCREMENT
        dq = np.linalg.solve(self._kinematics.jacobian(q), move)
        self._start_move(s, q_cmd, t, dq, self._limits, kind)
        s.steps += 1
        if kind == StepKind.INCREMENT:
            s.increments += 1
        else:
            s.corrections += 1


def add_heuristic_controller(builder, station, config: HeuristicConfig,
                             safety: SafetyConfig) -> InteractionHandles:
    """Adds a ``HeuristicInteractionController`` named ``controller`` to ``builder`` and wires
    it to ``station`` (a ``ClampStation`` on the position interface, already in the
    builder): it starts from the station's seat, times its moves at the arm's joint velocity
    limits and decides once per command period.  The only model it uses is the arm's
    kinematics (its Jacobian)."""
    arm = station.config.arm
    controller = builder.AddNamedSystem("controller", HeuristicInteractionController(
        station.kinematics, config, safety, arm.joint_velocity_limit_rad_per_s,
        arm.command_period_s, station.initial_joint_angles))
    connect_to_station(builder, station, controller)
    return InteractionHandles(controller)

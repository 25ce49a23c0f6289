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

Safety stop: if F_z, |F_x| or |T_y| passes its safety limit (``SafetyConfig``) in any period, the controller holds
its command and the run ends as failed.  All state (phase, loop, counters, timer, commanded
angles, the last recorded point) lives in the Context's discrete state.  The output port
``record`` publishes the last recorded point; a logger on it at the command period holds the
interaction log (``records_from_samples`` turns its samples into rows).
"""

from __future__ import annotations

import numpy as np

from drake_clamp.scenario import HeuristicConfig, SafetyConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.systems.records import NO_RECORD, RECORD_SIZE, make_record
from drake_clamp.systems.step_machine import (DONE, FAILED, FAILURES, SETTLING,  # noqa: F401
                                              WAITING, StepMachineController)

TORQUE_LOOP, SHEAR_LOOP = 0, 1
KINDS = ("initial", "increment", "torque_correction", "shear_correction")  # in STEP_KINDS

# Discrete state: phase, decide at, failure (the base's), then the loop, counters and the
# last move's kind, the commanded angles and the last record.
_PHASE, _DECIDE_AT, _FAILURE, _LOOP, _STEPS, _INCREMENTS, _CORRECTIONS, _KIND = range(8)
_Q = slice(8, 11)
_RECORD = slice(11, 11 + RECORD_SIZE)
STATE_SIZE = 11 + RECORD_SIZE


class HeuristicInteractionController(StepMachineController):
    """Inputs ``joint_position_measured`` (rad) and ``wrench_measured`` ([F_z, F_x, T_y] in
    N, N, N m); outputs ``joint_position_command`` (rad) and ``record``, from state.

    ``initialize(context, q0)`` sets the commanded angles to the initial pose."""

    Q, RECORD = _Q, _RECORD

    def __init__(self, kinematics: ArmKinematics, config: HeuristicConfig, safety: SafetyConfig,
                 velocity_limit_rad_per_s, period_s: float):
        self._kinematics = kinematics
        self._limits = np.asarray(velocity_limit_rad_per_s, dtype=float)
        super().__init__(config, safety, STATE_SIZE, period_s)

    def initialize(self, context, q0) -> None:
        state = np.zeros(STATE_SIZE)
        state[_Q] = q0
        state[_RECORD] = NO_RECORD
        context.SetDiscreteState(0, state)

    def counters(self, context) -> dict:
        s = context.get_discrete_state(self._state).get_value()
        return {"iterations": int(s[_STEPS]), "increments": int(s[_INCREMENTS]),
                "corrections": int(s[_CORRECTIONS]), "succeeded": int(s[_PHASE]) == DONE,
                "failure_reason": FAILURES[int(s[_FAILURE])]}

    # ---- the step machine --------------------------------------------------------------
    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value().copy()
        w = self._gate(context, s)
        if w is not None:
            t = context.get_time()
            c = self._config
            q = self._q_in.Eval(context)
            within = abs(w[2]) <= c.torque_threshold_Nm and abs(w[1]) <= c.shear_threshold_N
            s[_RECORD] = make_record(t, KINDS[int(s[_KIND])], within, w, q, s[_Q])
            self._decide(t, w, q, s)
        discrete_state.set_value(self._state, s)

    def _decide(self, t, w, q, s):
        c = self._config
        f_z, f_x, t_y = w
        if s[_STEPS] >= c.max_steps:
            s[_PHASE], s[_FAILURE] = FAILED, 4
            return
        if s[_LOOP] == SHEAR_LOOP and abs(f_x) > c.shear_threshold_N:
            move, kind = [0.0, -np.sign(f_x) * c.correction_distance_m, 0.0], 3
        else:
            s[_LOOP] = TORQUE_LOOP
            if abs(t_y) > c.torque_threshold_Nm:
                move, kind = [0.0, 0.0, -np.sign(t_y) * c.correction_angle_rad], 2
            elif abs(f_x) > c.shear_threshold_N:
                s[_LOOP] = SHEAR_LOOP
                move, kind = [0.0, -np.sign(f_x) * c.correction_distance_m, 0.0], 3
            elif f_z >= c.target_normal_force_N:
                s[_PHASE] = DONE
                return
            else:
                move, kind = [c.increment_m, 0.0, 0.0], 1
        dq = np.linalg.solve(self._kinematics.jacobian(q), move)
        self._start_move(s, t, dq, self._limits)
        s[_KIND] = kind
        s[_STEPS] += 1
        s[_INCREMENTS if kind == 1 else _CORRECTIONS] += 1


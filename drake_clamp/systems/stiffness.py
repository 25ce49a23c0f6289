"""Stiffness estimation and the stiffness-based controlled interaction (thesis chapter 4).

``StiffnessEstimator`` keeps K_m (Eq. 4.7) by one scalar Kalman filter per element
(``drake_clamp.learning.kalman``), fed by the controller's ``record`` port: every new record
is compared with the previous one, and a record after a move commanded on one joint alone,
whose sensed angle changed at least ``min_measured_move_rad``, gives that joint's column a
measurement y = dF/dtheta_i (Eq. 4.8, dtheta from the station's joint sensor).
The first ``probe_records`` records after the initial point are the initialization probes:
their samples give K_m's first estimate and each element's variance sigma^2 (Table 4.1's
procedure), which is the filter's Q and its first prior variance.

``StiffnessBasedController`` runs Algorithm 3: probe each joint (+d, -d, repeated), then per
step raise the force target by dF_z and command dTheta = K^-1 dF_d (Eq. 4.9) with
dF_d = [target - F_z, -F_x, -T_y], applying and recording each joint's share in turn so the
filter gets its column (``variant="joint_by_joint"``, as written) or as one synchronized move
of all joints (``"synchronized"``, ours); while |F_x| or |T_y| is over its threshold, correct
with one move of all joints.  Same timing, safety stop and record port as the heuristic
controller.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.learning.kalman import column_measurements, initial_estimate, kalman_update
from drake_clamp.scenario import SafetyConfig, StiffnessConfig
from drake_clamp.systems.records import NO_RECORD, RECORD_SIZE, make_record
from drake_clamp.systems.step_machine import (DONE, FAILED, FAILURES, PROBE_FAILURE,
                                              StepMachineController)

# ---- the estimator ------------------------------------------------------------------------
# state: [last record time, has previous, records seen, initialized, previous F (3),
#         previous theta (3), previous theta_cmd (3), K (9), P (9), Q (9), probes (max x 4)]
_E_TIME, _E_HAS_PREV, _E_SEEN, _E_INIT = range(4)
_E_F, _E_THETA, _E_CMD = slice(4, 7), slice(7, 10), slice(10, 13)
_E_K, _E_P, _E_Q = slice(13, 22), slice(22, 31), slice(31, 40)
_E_BUFFER = 40
MAX_PROBES = 60


class StiffnessEstimator(LeafSystem):
    """Input ``record`` (the controller's); outputs ``stiffness_estimate`` (K_m, 9, row-major:
    rows F_z, F_x, T_y in N/rad, N/rad, N m/rad; columns joints) and ``stiffness_variance``
    (9, its posterior variance P), both zero until the probes are in, and NaN if a joint's
    probes never moved it.  dtheta is the change
    of the record's sensed joint angles (``column_measurements``)."""

    def __init__(self, probe_records: int, min_measured_move_rad: float, variance_floor,
                 period_s: float):
        super().__init__()
        if not 3 <= probe_records <= MAX_PROBES:
            raise ValueError(f"probe_records must be in [3, {MAX_PROBES}] (got {probe_records})")
        self._probes = int(probe_records)
        self._min_move = float(min_measured_move_rad)
        self._floor = np.asarray(variance_floor, dtype=float)
        self._record = self.DeclareVectorInputPort("record", RECORD_SIZE)
        size = _E_BUFFER + 4 * MAX_PROBES
        state = np.zeros(size)
        state[_E_TIME] = -1.0
        self._state = self.DeclareDiscreteState(state)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("stiffness_estimate", 9, self._output(_E_K),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("stiffness_variance", 9, self._output(_E_P),
                                     {self.xd_ticket()})

    def _output(self, part):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state).get_value()[part])
        return calc

    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value().copy()
        r = self._record.Eval(context)
        if r[0] < 0 or r[0] == s[_E_TIME]:
            return
        s[_E_TIME] = r[0]
        F, theta, command = r[3:6], r[6:9], r[9:12]
        if s[_E_HAS_PREV]:
            seen = int(s[_E_SEEN])
            for joint, y in column_measurements(F - s[_E_F], theta - s[_E_THETA],
                                                command - s[_E_CMD], self._min_move).items():
                if seen < self._probes:
                    start = _E_BUFFER + 4 * seen
                    s[start:start + 4] = np.concatenate([y, [joint]])
                elif s[_E_INIT]:
                    K, P, Q = (s[p].reshape(3, 3) for p in (_E_K, _E_P, _E_Q))
                    for row in range(3):
                        K[row, joint], P[row, joint] = kalman_update(
                            K[row, joint], P[row, joint], y[row], Q[row, joint])
                    s[_E_K], s[_E_P] = K.ravel(), P.ravel()
            s[_E_SEEN] = seen + 1
            if s[_E_SEEN] == self._probes and not s[_E_INIT]:
                buffer = s[_E_BUFFER:_E_BUFFER + 4 * self._probes].reshape(-1, 4)
                measured = np.any(buffer != 0, axis=1)
                try:
                    K0, sigma2 = initial_estimate(buffer[measured, :3], buffer[measured, 3],
                                                  self._floor)
                except ValueError:  # a joint's probes never moved it: no estimate (NaN)
                    K0 = sigma2 = np.full((3, 3), np.nan)
                s[_E_K], s[_E_P], s[_E_Q] = K0.ravel(), sigma2.ravel(), sigma2.ravel()
                s[_E_INIT] = 1.0
        s[_E_F], s[_E_THETA], s[_E_CMD], s[_E_HAS_PREV] = F, theta, command, 1.0
        discrete_state.set_value(self._state, s)


# ---- the controller ------------------------------------------------------------------------
# state: [phase, decide at, failure (the base's), probes done, next joint of the pending
#         increment (3 = none), increments, corrections, kind, force target, fallbacks,
#         estimate state (0 probing, 1 waiting for the estimator's first estimate, 2 ready),
#         pending dTheta (3), commanded theta (3), record (12)]
(_PHASE, _DECIDE_AT, _FAILURE, _PROBES, _NEXT_JOINT, _INCREMENTS, _CORRECTIONS, _KIND,
 _TARGET, _FALLBACKS, _ESTIMATE) = range(11)
_PENDING, _Q = slice(11, 14), slice(14, 17)
_RECORD = slice(17, 17 + RECORD_SIZE)
_SIZE = 17 + RECORD_SIZE
_KINDS = ("initial", "probe", "increment", "correction", "joint_move")


def stiffness_moves(K: np.ndarray, dF: np.ndarray, max_condition: float,
                    max_joint_step_rad: float) -> tuple[np.ndarray, bool]:
    """dTheta = K^-1 dF (Eq. 4.9), and whether the fallback was used.

    Fallback, where K is singular or its condition number exceeds ``max_condition``: the
    damped least-squares solution K^T (K K^T + lambda^2 I)^-1 dF with lambda = 1e-3 of K's
    largest singular value, which moves little along directions K barely sees instead of
    blowing up.  Either way each joint's share is clipped to ``max_joint_step_rad``."""
    K = np.asarray(K, dtype=float)
    singular = np.linalg.svd(K, compute_uv=False)
    fallback = not np.all(np.isfinite(K)) or singular[-1] <= singular[0] / max_condition
    if fallback:
        damping = (1e-3 * singular[0]) ** 2 if np.isfinite(singular[0]) and singular[0] > 0 else 1.0
        K = np.nan_to_num(K)
        dtheta = K.T @ np.linalg.solve(K @ K.T + damping * np.eye(3), dF)
    else:
        dtheta = np.linalg.solve(K, dF)
    return np.clip(dtheta, -max_joint_step_rad, max_joint_step_rad), fallback


class StiffnessBasedController(StepMachineController):
    """Inputs ``joint_position_measured`` (rad), ``wrench_measured`` ([F_z, F_x, T_y]) and
    ``stiffness_estimate`` (9, from StiffnessEstimator); outputs ``joint_position_command``
    (rad) and ``record``, from state."""

    Q, RECORD = _Q, _RECORD

    def __init__(self, config: StiffnessConfig, safety: SafetyConfig, velocity_limit_rad_per_s,
                 period_s: float):
        self._limits = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._synchronized = config.variant == "synchronized"
        super().__init__(config, safety, _SIZE, period_s)
        self._k_in = self.DeclareVectorInputPort("stiffness_estimate", 9)

    @property
    def probe_records(self) -> int:
        return 2 * 3 * self._config.probes_per_joint

    def initialize(self, context, q0) -> None:
        s = np.zeros(_SIZE)
        s[_Q], s[_RECORD], s[_NEXT_JOINT] = q0, NO_RECORD, 3
        context.SetDiscreteState(0, s)

    def counters(self, context) -> dict:
        s = context.get_discrete_state(self._state).get_value()
        iterations = int(s[_INCREMENTS] + s[_CORRECTIONS])
        return {"iterations": iterations, "increments": int(s[_INCREMENTS]),
                "corrections": int(s[_CORRECTIONS]), "probes": int(s[_PROBES]),
                "fallbacks": int(s[_FALLBACKS]), "succeeded": int(s[_PHASE]) == DONE,
                "failure_reason": FAILURES[int(s[_FAILURE])]}

    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value().copy()
        w = self._gate(context, s)
        if w is not None:
            self._step(context, w, s)
        discrete_state.set_value(self._state, s)

    def _step(self, context, w, s):
        c, t = self._config, context.get_time()
        within = abs(w[1]) <= c.shear_threshold_N and abs(w[2]) <= c.torque_threshold_Nm
        K = self._k_in.Eval(context).reshape(3, 3)
        if s[_ESTIMATE] == 1:  # the last probe is recorded; the estimator takes a period
            if np.any(np.isnan(K)):
                s[_PHASE], s[_FAILURE] = FAILED, PROBE_FAILURE
                return
            if np.any(K):
                s[_ESTIMATE] = 2
                self._decide(t, w, within, s, K)
            return
        q = self._q_in.Eval(context)
        s[_RECORD] = make_record(t, _KINDS[int(s[_KIND])], within, w, q, s[_Q])
        if s[_ESTIMATE] == 0 and s[_PROBES] >= self.probe_records:
            s[_ESTIMATE] = 1  # decide once the estimator has read this record
        else:
            self._decide(t, w, within, s, K)

    def _decide(self, t, w, within, s, K):
        c = self._config
        dq = np.zeros(3)
        if s[_PROBES] < self.probe_records:  # Algorithm 3 lines 8-12, repeated for sigma^2
            p = int(s[_PROBES])
            joint, sign = p // (2 * c.probes_per_joint), 1.0 if p % 2 == 0 else -1.0
            dq[joint] = sign * c.probe_move_rad
            s[_PROBES] += 1
            kind = 1
        elif s[_NEXT_JOINT] < 3:  # the rest of an increment, one joint at a time (lines 17-20)
            joint = int(s[_NEXT_JOINT])
            dq[joint] = s[_PENDING][joint]
            s[_NEXT_JOINT] += 1
            kind = 2 if joint == 2 else 4
        else:
            if s[_INCREMENTS] + s[_CORRECTIONS] >= c.max_steps:
                s[_PHASE], s[_FAILURE] = FAILED, 4
                return
            if within and w[0] >= c.target_normal_force_N:
                s[_PHASE] = DONE
                return
            if within:  # lines 15-16: raise the target, plan the increment
                s[_TARGET] = min(s[_TARGET] + c.normal_force_increment_N,
                                 c.target_normal_force_N + c.final_margin_N)
            dF = np.array([s[_TARGET] - w[0], -w[1], -w[2]])
            moves, fallback = stiffness_moves(K, dF, c.max_condition, c.max_joint_step_rad)
            s[_FALLBACKS] += fallback
            if within and self._synchronized:  # ours: the whole move at once
                dq = moves
                s[_INCREMENTS] += 1
                kind = 2
            elif within:
                s[_PENDING], s[_NEXT_JOINT] = moves, 1
                dq[0] = moves[0]
                s[_INCREMENTS] += 1
                kind = 4
            else:  # lines 24-27: one correction move of all joints
                dq = moves
                s[_CORRECTIONS] += 1
                kind = 3
        self._start_move(s, t, dq, self._limits)
        s[_KIND] = kind

"""Stiffness estimation and the stiffness-based controlled interaction (thesis chapter 4).

``StiffnessEstimator`` keeps K_m (Eq. 4.7) by a Kalman filter (``drake_clamp.learning.kalman``),
fed by the controller's ``record`` port: every new record is compared with the previous one.
The default ``matrix`` filter learns from every move, of any set of joints, through
dW = K dtheta with the sensed change of all three joints; the thesis's ``elementwise``
filters learn only from moves commanded on one joint (Eq. 4.8).  The estimate starts from
the initialization probes (Table 4.1's procedure; least squares for the matrix filter) or,
with ``stiffness.start: model``, from the workpiece's nominal stiffness through the arm's
kinematics, with no probes.

``StiffnessBasedController`` runs Algorithm 3: probe each joint (+d, -d, repeated), then per
step raise the force target by dF_z and command dTheta = K^-1 dF_d (Eq. 4.9) with
dF_d = [target - F_z, -F_x, -T_y], applying and recording each joint's share in turn
(``variant="joint_by_joint"``, as written) or as one synchronized move of all joints
(``"synchronized"``, ours); while |F_x| or |T_y| is over its threshold, correct with one move
of all joints.  Same timing, safety stop and record port as the heuristic controller.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import LeafSystem

from drake_clamp.learning.kalman import (column_measurements, initial_estimate, kalman_update,
                                         least_squares_estimate, matrix_kalman_update,
                                         process_noise)
from drake_clamp.learning.record import (NO_RECORD, RECORD_SIZE, THETA, THETA_CMD, WRENCH,
                                         Failure, Phase, StepKind, make_record)
from drake_clamp.scenario import SafetyConfig, StiffnessConfig
from drake_clamp.systems.records import Record
from drake_clamp.systems.step_machine import (MACHINE_FIELDS, InteractionHandles,
                                             StepMachineController, connect_to_station)

# ---- the estimator ------------------------------------------------------------------------
MAX_PROBES = 60
FILTERS = ("matrix", "elementwise")
EstimatorState = namedview("EstimatorState", ("seen", "initialized", "updates"))
_PROBE = slice(0, 7)  # a buffered probe: [dW (3), dtheta sensed (3), commanded joint]


class StiffnessEstimator(LeafSystem):
    """Input ``record`` (the controller's); outputs ``stiffness_estimate`` (K_m, 9, row-major:
    rows F_z, F_x, T_y in N/rad, N/rad, N m/rad; columns joints) and ``stiffness_variance``
    (9, the diagonal of its covariance P), both zero until the estimate exists, and NaN if
    the probes could not give one.  Each new record is compared with the previous one: dW and
    dtheta are the changes of its measured wrench and sensed joint angles.

    ``filter`` (``drake_clamp.learning.kalman``): ``"matrix"`` updates K from every move whose
    sensed change reaches ``min_measured_move_rad`` on some joint, through dW = K dtheta,
    with measurement variances R_r = s_r^2 + 2 sigma_r(W)^2 (the probes' residual variance
    about the linear model plus the white F/T noise of two readings, ``sensor_noise_std``
    per channel, the sensor's resolution; its calibration error is a fixed gain, which the
    estimate absorbs, not noise) and the
    process noise ``process_noise_per_N`` (``kalman.process_noise``); ``"elementwise"`` is the
    thesis as written (Eqs. 4.10-4.17): per-element filters fed by single-joint moves only,
    no process noise.

    Start: with ``prior`` = (K0 (3, 3), P0 (9, 9)) the estimate exists from the first period
    (``probe_records`` = 0; the matrix filter only); otherwise the first ``probe_records``
    records after the initial point are the initialization probes: the matrix filter fits
    them by least squares (``least_squares_estimate``), the elementwise one takes each
    element's mean and variance (Table 4.1's procedure, ``initial_estimate``).

    Discrete state: ``progress`` (``EstimatorState``: records ``seen`` after the first,
    ``initialized`` 0/1, filter ``updates`` after the start), ``previous`` (the last record
    read, a ``Record``), K (9), P (81, row-major 9 x 9), Q (9: the elementwise filter's
    Eq. 4.12 variance), s^2 (3: the matrix filter's residual variances) and the probes
    (``MAX_PROBES`` x [dW, dtheta, joint]).

    .. pydrake_system::

        name: StiffnessEstimator
        input_ports:
        - record
        output_ports:
        - stiffness_estimate
        - stiffness_variance
    """

    def __init__(self, probe_records: int, min_measured_move_rad: float, variance_floor,
                 period_s: float, filter: str = "matrix", process_noise_per_N=(0.0, 0.0, 0.0),
                 sensor_noise_std=(0.0, 0.0, 0.0), prior=None):
        super().__init__()
        if filter not in FILTERS:
            raise ValueError(f"filter must be one of {FILTERS} (got {filter!r})")
        if prior is None and not 3 <= probe_records <= MAX_PROBES:
            raise ValueError(f"probe_records must be in [3, {MAX_PROBES}] (got {probe_records})")
        if prior is not None and (probe_records != 0 or filter != "matrix"):
            raise ValueError("a prior stiffness replaces the probes, on the matrix filter")
        self._probes = int(probe_records)
        self._min_move = float(min_measured_move_rad)
        self._floor = np.asarray(variance_floor, dtype=float)
        self._matrix = filter == "matrix"
        self._process_per_N = np.asarray(process_noise_per_N, dtype=float)
        self._noise_variance = np.asarray(sensor_noise_std, dtype=float) ** 2
        K0, P0 = np.zeros(9), np.zeros((9, 9))
        if prior is not None:
            K0 = np.asarray(prior[0], dtype=float).ravel()
            P0 = np.asarray(prior[1], dtype=float).reshape(9, 9)
        self._record = self.DeclareVectorInputPort("record", RECORD_SIZE)
        self._progress = self.DeclareDiscreteState(
            np.array([0.0, 0.0 if prior is None else 1.0, 0.0]))
        self._previous = self.DeclareDiscreteState(NO_RECORD)
        self._K = self.DeclareDiscreteState(K0)
        self._P = self.DeclareDiscreteState(P0.ravel())
        self._Q = self.DeclareDiscreteState(9)
        self._residual = self.DeclareDiscreteState(3)
        self._buffer = self.DeclareDiscreteState(7 * MAX_PROBES)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("stiffness_estimate", self._K)
        self.DeclareVectorOutputPort("stiffness_variance", 9, self._calc_variance)

    def _calc_variance(self, context, output):
        output.SetFromVector(np.diag(context.get_discrete_state(self._P).value().reshape(9, 9)))

    def updates(self, context) -> int:
        """Filter updates after the start (the probes or the prior)."""
        return int(EstimatorState(context.get_discrete_state(self._progress).value()).updates)

    def _update(self, context, discrete_state):
        r = Record(self._record.Eval(context))
        previous = Record(discrete_state.get_mutable_value(self._previous))
        if r.time_s < 0 or r.time_s == previous.time_s:
            return
        if previous.time_s >= 0:
            self._measure(r, previous, discrete_state)
        previous[:] = r[:]

    def _measure(self, r, previous, discrete_state):
        progress = EstimatorState(discrete_state.get_mutable_value(self._progress))
        k = discrete_state.get_mutable_value(self._K)
        P = discrete_state.get_mutable_value(self._P).reshape(9, 9)
        Q = discrete_state.get_mutable_value(self._Q)
        residual = discrete_state.get_mutable_value(self._residual)
        buffer = discrete_state.get_mutable_value(self._buffer).reshape(MAX_PROBES, 7)
        dW, dtheta = r[WRENCH] - previous[WRENCH], r[THETA] - previous[THETA]
        seen = int(progress.seen)
        progress.seen = seen + 1
        if not progress.initialized:
            columns = column_measurements(dW, dtheta, r[THETA_CMD] - previous[THETA_CMD],
                                          self._min_move)
            joint = next(iter(columns), -1)
            buffer[seen] = np.concatenate([dW, dtheta, [joint]])
            if progress.seen == self._probes:
                k[:], P[:], Q[:], residual[:] = self._initial(buffer[:self._probes])
                progress.initialized = 1.0
        elif self._matrix:
            if np.max(np.abs(dtheta)) >= self._min_move:
                R = residual + 2.0 * self._noise_variance
                W = process_noise(k, self._process_per_N, dW[0])
                k[:], P[:] = matrix_kalman_update(k, P, dW, dtheta, R, W)
                progress.updates += 1
        else:
            K = k.reshape(3, 3)
            for joint, y in column_measurements(dW, dtheta, r[THETA_CMD] - previous[THETA_CMD],
                                                self._min_move).items():
                for row in range(3):
                    e = 3 * row + joint
                    K[row, joint], P[e, e] = kalman_update(K[row, joint], P[e, e], y[row], Q[e])
                progress.updates += 1

    def _initial(self, probes):
        """(K, P, Q, s^2) from the buffered probes, NaN where they give no estimate."""
        dW, dtheta, joints = probes[:, :3], probes[:, 3:6], probes[:, 6]
        try:
            if self._matrix:
                K0, P0, R = least_squares_estimate(dW, dtheta, np.zeros(3))
                return K0.ravel(), P0, np.zeros(9), R
            measured = joints >= 0
            samples = dW[measured] / dtheta[measured, joints[measured].astype(int)][:, None]
            K0, sigma2 = initial_estimate(samples, joints[measured], self._floor)
            return K0.ravel(), np.diag(sigma2.ravel()), sigma2.ravel(), np.zeros(3)
        except ValueError:  # a joint's probes never moved it: no estimate (NaN)
            return np.full(9, np.nan), np.full((9, 9), np.nan), np.full(9, np.nan), np.full(3, np.nan)


# ---- the controller ------------------------------------------------------------------------
class Estimate(IntEnum):
    """Where the controller is with the estimator's K."""

    PROBING = 0
    AWAITING = 1  # the last probe is recorded; the estimator takes a period
    READY = 2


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
    """Inputs ``joint_position_measured`` (rad), ``wrench_measured`` ([F_z, F_x, T_y] in N,
    N, N m) and ``stiffness_estimate`` (9, from StiffnessEstimator); outputs
    ``joint_position_command`` (rad, from ``initial_position``) and ``record``, from state.

    ``State``: the base's fields, then ``probes`` (done), ``next_joint`` (of the pending
    increment, 3 = none), ``increments``, ``corrections``, ``target`` (the force target, N),
    ``fallbacks`` (damped solves) and ``estimate`` (Estimate); a further state group holds
    the pending increment dTheta (rad).

    .. pydrake_system::

        name: StiffnessBasedController
        input_ports:
        - joint_position_measured
        - wrench_measured
        - stiffness_estimate
        output_ports:
        - joint_position_command
        - record
    """

    State = namedview("StiffnessState", MACHINE_FIELDS + (
        "probes", "next_joint", "increments", "corrections", "target", "fallbacks", "estimate"))

    def __init__(self, config: StiffnessConfig, safety: SafetyConfig, velocity_limit_rad_per_s,
                 period_s: float, initial_position):
        self._limits = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._synchronized = config.variant == "synchronized"
        ready = {"estimate": Estimate.READY} if config.start == "model" else {}
        super().__init__(config, safety, period_s, initial_position, {"next_joint": 3, **ready})
        self._pending = self.DeclareDiscreteState(3)
        self._k_in = self.DeclareVectorInputPort("stiffness_estimate", 9)

    @property
    def probe_records(self) -> int:
        """Initialization probes: none when the estimate starts from a prior
        (``stiffness.start: model``)."""
        return 0 if self._config.start == "model" else 2 * 3 * self._config.probes_per_joint

    def counters(self, context) -> dict:
        s = self.state(context)
        iterations = int(s.increments + s.corrections)
        return {"iterations": iterations, "increments": int(s.increments),
                "corrections": int(s.corrections), "probes": int(s.probes),
                "fallbacks": int(s.fallbacks), **self._counters(s)}

    def _step(self, context, w, s, q_cmd, record, discrete_state):
        c, t = self._config, context.get_time()
        within = abs(w[1]) <= c.shear_threshold_N and abs(w[2]) <= c.torque_threshold_Nm
        K = self._k_in.Eval(context).reshape(3, 3)
        pending = discrete_state.get_mutable_value(self._pending)
        if s.estimate == Estimate.AWAITING:
            if np.any(np.isnan(K)):
                self._fail(s, Failure.PROBE_DID_NOT_MOVE)
                return
            if np.any(K):
                s.estimate = Estimate.READY
                self._decide(t, w, within, s, q_cmd, pending, K)
            return
        q = self._q_in.Eval(context)
        record[:] = make_record(t, StepKind(int(s.kind)), within, w, q, q_cmd)
        if s.estimate == Estimate.PROBING and s.probes >= self.probe_records:
            s.estimate = Estimate.AWAITING  # decide once the estimator has read this record
        else:
            self._decide(t, w, within, s, q_cmd, pending, K)

    def _decide(self, t, w, within, s, q_cmd, pending, K):
        c = self._config
        dq = np.zeros(3)
        if s.probes < self.probe_records:  # Algorithm 3 lines 8-12, repeated for sigma^2
            p = int(s.probes)
            joint, sign = p // (2 * c.probes_per_joint), 1.0 if p % 2 == 0 else -1.0
            dq[joint] = sign * c.probe_move_rad
            s.probes += 1
            kind = StepKind.PROBE
        elif s.next_joint < 3:  # the rest of an increment, one joint at a time (lines 17-20)
            joint = int(s.next_joint)
            dq[joint] = pending[joint]
            s.next_joint += 1
            kind = StepKind.INCREMENT if joint == 2 else StepKind.JOINT_MOVE
        else:
            if s.increments + s.corrections >= c.max_steps:
                self._fail(s, Failure.NO_CONVERGENCE)
                return
            if within and w[0] >= c.target_normal_force_N:
                s.phase = Phase.DONE
                return
            if within:  # lines 15-16: raise the target, plan the increment
                s.target = min(s.target + c.normal_force_increment_N,
                               c.target_normal_force_N + c.final_margin_N)
            dF = np.array([s.target - w[0], -w[1], -w[2]])
            moves, fallback = stiffness_moves(K, dF, c.max_condition, c.max_joint_step_rad)
            s.fallbacks += fallback
            if within and self._synchronized:  # ours: the whole move at once
                dq = moves
                s.increments += 1
                kind = StepKind.INCREMENT
            elif within:
                pending[:], s.next_joint = moves, 1
                dq[0] = moves[0]
                s.increments += 1
                kind = StepKind.JOINT_MOVE
            else:  # lines 24-27: one correction move of all joints
                dq = moves
                s.corrections += 1
                kind = StepKind.CORRECTION
        self._start_move(s, q_cmd, t, dq, self._limits, kind)


def add_stiffness_estimator(builder, config: StiffnessConfig, station, controller,
                            period_s: float) -> StiffnessEstimator:
    """Adds the ``StiffnessEstimator`` for ``controller`` (a ``StiffnessBasedController``) on
    ``station`` (a ``ClampStation``: its sensor's noise model, and with ``start: model`` its
    nominal K_m as the prior) and connects record -> estimator -> stiffness_estimate."""
    prior = None
    if config.start == "model":
        K0 = station.nominal_joint_stiffness()
        std = config.prior_relative_std * np.linalg.norm(K0, axis=1)
        prior = (K0, np.diag(np.repeat(std**2, 3)))
    sensor = station.config.sensor
    estimator = builder.AddNamedSystem("stiffness_estimator", StiffnessEstimator(
        controller.probe_records, config.min_measured_move_rad, config.variance_floor, period_s,
        filter=config.filter, process_noise_per_N=config.process_noise_per_N,
        sensor_noise_std=sensor.resolution, prior=prior))
    builder.Connect(controller.GetOutputPort("record"), estimator.GetInputPort("record"))
    builder.Connect(estimator.GetOutputPort("stiffness_estimate"),
                    controller.GetInputPort("stiffness_estimate"))
    return estimator


def add_stiffness_controller(builder, station, config: StiffnessConfig,
                             safety: SafetyConfig) -> InteractionHandles:
    """Adds a ``StiffnessBasedController`` named ``controller`` and its
    ``StiffnessEstimator`` (``add_stiffness_estimator``) to ``builder`` and wires them to
    ``station`` (a ``ClampStation`` on the position interface, already in the builder): the
    controller starts from the station's seat, times its moves at the arm's joint velocity
    limits and decides once per command period on the estimator's K_m."""
    arm = station.config.arm
    controller = builder.AddNamedSystem("controller", StiffnessBasedController(
        config, safety, arm.joint_velocity_limit_rad_per_s, arm.command_period_s,
        station.initial_joint_angles))
    estimator = add_stiffness_estimator(builder, config, station, controller,
                                        arm.command_period_s)
    connect_to_station(builder, station, controller)
    return InteractionHandles(controller, estimator)
